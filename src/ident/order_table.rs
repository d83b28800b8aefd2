//! The order table: one structure over a range of orders × independent trials, each cell
//! fitted and scored, summarised per order, with a recommended order and the reason.
//!
//! Orders: n = 1…10 by default with na = nb = n and nc = n (ARMAX, [`NcMode::Equal`]),
//! nc = 1 ([`NcMode::One`]) or nc = 0 (ARX); nk is given or estimated by
//! [`delay::estimate_delay`] on each trial's estimation window (the most frequent value, the
//! smallest on a tie). Trials are independent experiments (e.g. PRBS seeds run on the plant)
//! given as datasets or produced by a closure; every trial is cut into the same estimation
//! and (optional) validation row ranges.
//!
//! Cells run in parallel (rayon) and are collected in (order, trial) order; each fit is
//! sequential and deterministic, and all reductions run afterwards in that fixed order, so
//! the table is bit-identical for any thread count. Progress goes to a callback.
//!
//! Per order: mean and standard deviation over trials of AIC, BIC, FPE, RMSE, fit % (and the
//! validation RMSE and fit %), whether A is stable and C minimum phase in every trial, near
//! pole–zero cancellations ([`validation::CANCELLATION_DISTANCE`]), the Ljung–Box whiteness
//! test (99 %), and in how many trials each criterion (AIC, BIC, FPE, validation fit) picked
//! the order.
//!
//! **Recommendation rule.** An order is admissible when every trial fitted, A is stable and
//! C minimum phase in every trial, most trials show no near pole–zero cancellation and most
//! trials pass the whiteness test. Among the admissible orders, the lowest one whose mean BIC
//! is within [`BIC_MARGIN_PER_SAMPLE`]·N of the best admissible mean BIC is recommended
//! (0.02·N ≈ the one-step RMSE within 1 %). When no order is admissible, whiteness is dropped
//! first (soft-finger data with dry friction are never white), then the cancellation test;
//! the reason says which tests were dropped, and names the orders AIC and BIC alone would pick
//! with their over-fitting signs (instability, cancellations), so the reasoning is shown, not
//! hidden.

use std::collections::BTreeMap;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::criteria::{self, Scores};
use super::data::{self, FitOptions, MAX_ORDER};
use super::delay::{self, DelayOptions};
use super::model::{Model, Structure};
use super::validation;
use super::{ArmaxSpec, ArxSpec, IdentError};
use crate::experiment::Dataset;

/// Margin of the recommendation rule, in BIC units per prediction error.
pub const BIC_MARGIN_PER_SAMPLE: f64 = 0.02;

/// How nc follows n in an ARMAX table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NcMode {
    /// nc = n.
    Equal,
    /// nc = 1.
    One,
}

impl NcMode {
    /// Both rules, in the order the Identify step offers them.
    pub const ALL: [NcMode; 2] = [NcMode::Equal, NcMode::One];

    /// Display name ("nc = n", "nc = 1").
    pub fn name(self) -> &'static str {
        match self {
            NcMode::Equal => "nc = n",
            NcMode::One => "nc = 1",
        }
    }
}

/// What to tabulate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableSpec {
    /// ARX or ARMAX.
    pub structure: Structure,
    /// Orders n (na = nb = n).
    pub orders: Vec<usize>,
    /// nc rule for ARMAX (ignored for ARX).
    pub nc_mode: NcMode,
    /// The delay, or `None` to estimate it.
    pub nk: Option<usize>,
    /// A single model shape (na, nb, nc) instead of the `orders` sweep: the table then has
    /// one row, with n = na.
    pub shape: Option<(usize, usize, usize)>,
    /// Estimation rows of every trial (`None` = after the warm-up).
    pub estimation: Option<Range<usize>>,
    /// Validation rows of every trial (or of `validation_data`), if any.
    pub validation: Option<Range<usize>>,
    /// A separate validation record (fresh data) used instead of each trial's own rows; its
    /// rows are `validation` or, by default, those after its warm-up.
    #[serde(skip)]
    pub validation_data: Option<Dataset>,
    /// Remove the estimation means (also applied to the validation rows).
    pub detrend: bool,
    /// Iteration cap of the ARMAX optimiser.
    pub max_iterations: usize,
    /// Relative tolerance of the ARMAX optimiser ([`FitOptions::tolerance`]). The default
    /// 1e-4 is MATLAB's `armax` default (`Tolerance` 0.01 %): it leaves the criteria within
    /// about N·1e-4 (≈ 0.06 for N = 550) of their converged values, far inside the
    /// recommendation margin (0.02·N).
    pub tolerance: f64,
    /// ARMAX cells by the exact likelihood ([`FitOptions::exact`]); the default `false` uses
    /// the conditional likelihood, 2–3× faster at high orders, with criteria that differ by
    /// far less than the margin of the recommendation rule. Refit the chosen order with
    /// `exact` for the final model.
    pub exact: bool,
}

impl Default for TableSpec {
    fn default() -> Self {
        Self {
            structure: Structure::Armax,
            orders: (1..=10).collect(),
            nc_mode: NcMode::Equal,
            nk: None,
            shape: None,
            estimation: None,
            validation: None,
            validation_data: None,
            detrend: false,
            max_iterations: 100,
            tolerance: 1e-4,
            exact: false,
        }
    }
}

impl TableSpec {
    /// (na, nb, nc) of order n.
    pub fn orders_of(&self, n: usize) -> (usize, usize, usize) {
        if let Some(shape) = self.shape {
            return shape;
        }
        let nc = match (self.structure, self.nc_mode) {
            (Structure::Arx, _) => 0,
            (Structure::Armax, NcMode::Equal) => n,
            (Structure::Armax, NcMode::One) => 1,
        };
        (n, n, nc)
    }

    /// Fit order n on one dataset.
    pub fn fit(&self, n: usize, nk: usize, ds: &Dataset) -> Result<Model, IdentError> {
        let (na, nb, nc) = self.orders_of(n);
        let opts = FitOptions {
            range: self.estimation.clone(),
            detrend: self.detrend,
            max_iterations: self.max_iterations,
            tolerance: self.tolerance,
            exact: self.exact,
        };
        match self.structure {
            Structure::Arx => ArxSpec { na, nb, nk }.fit_with(ds, &opts),
            Structure::Armax => ArmaxSpec { na, nb, nc, nk }.fit_with(ds, &opts),
        }
    }
}

/// Progress of a running table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Cells finished (any order).
    pub done: usize,
    /// Cells in the table.
    pub total: usize,
    /// Order of the cell just finished.
    pub n: usize,
    /// Trial of the cell just finished.
    pub trial: usize,
}

/// One fitted cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Trial index.
    pub trial: usize,
    /// The model.
    pub model: Model,
    /// Scores on the estimation rows.
    pub est: Scores,
    /// Scores on the validation rows.
    pub val: Option<Scores>,
    /// A stable.
    pub stable: bool,
    /// C minimum phase.
    pub min_phase: bool,
    /// Near cancellations.
    pub cancellations: usize,
    /// Ljung–Box passed on the estimation residuals.
    pub white: bool,
}

/// Mean and standard deviation (over the successful trials).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one trial).
    pub std: f64,
}

impl Stat {
    fn of(x: &[f64]) -> Option<Self> {
        if x.is_empty() {
            return None;
        }
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let std = if x.len() > 1 {
            (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        Some(Self { mean, std })
    }
}

/// How many trials each criterion picked an order in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Picks {
    /// Lowest AIC.
    pub aic: usize,
    /// Lowest BIC.
    pub bic: usize,
    /// Lowest FPE.
    pub fpe: usize,
    /// Highest validation fit.
    pub val_fit: usize,
}

/// One row of the table (one order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrderRow {
    /// The order n.
    pub n: usize,
    /// Order of A.
    pub na: usize,
    /// Number of B coefficients.
    pub nb: usize,
    /// Order of C.
    pub nc: usize,
    /// Delay.
    pub nk: usize,
    /// Trials fitted.
    pub fitted: usize,
    /// Trials whose fit failed, with the first error.
    pub failures: usize,
    /// The first failure message, if any.
    pub error: Option<String>,
    /// Trials where the ARMAX optimiser did not converge.
    pub not_converged: usize,
    /// AIC (mean, std).
    pub aic: Option<Stat>,
    /// BIC.
    pub bic: Option<Stat>,
    /// FPE (cm²).
    pub fpe: Option<Stat>,
    /// One-step RMSE on estimation rows (cm).
    pub rmse: Option<Stat>,
    /// Simulation fit % on estimation rows.
    pub fit: Option<Stat>,
    /// One-step RMSE on validation rows (cm).
    pub val_rmse: Option<Stat>,
    /// Simulation fit % on validation rows.
    pub val_fit: Option<Stat>,
    /// A stable and C minimum phase in every fitted trial.
    pub stable: bool,
    /// Largest number of near cancellations in one trial.
    pub cancellations: usize,
    /// Trials with at least one near cancellation.
    pub cancellation_trials: usize,
    /// Residuals white in most fitted trials.
    pub white: bool,
    /// Trials with white residuals.
    pub white_trials: usize,
    /// Criterion picks.
    pub picks: Picks,
}

/// The recommended order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recommendation {
    /// The order n.
    pub n: usize,
    /// One line: why.
    pub reason: String,
}

/// The whole table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrderTable {
    /// ARX or ARMAX.
    pub structure: Structure,
    /// nc rule.
    pub nc_mode: NcMode,
    /// Whether u and y were detrended (mean removal).
    pub detrend: bool,
    /// The delay used.
    pub nk: usize,
    /// Number of trials.
    pub trials: usize,
    /// Estimation rows.
    pub estimation: Range<usize>,
    /// Validation rows.
    pub validation: Option<Range<usize>>,
    /// One row per order.
    pub rows: Vec<OrderRow>,
    /// The recommendation, when any order fitted.
    pub recommended: Option<Recommendation>,
    /// Every cell, `cells[order index][trial]` (`None` where the fit failed).
    #[serde(skip)]
    pub cells: Vec<Vec<Option<Cell>>>,
}

impl OrderTable {
    /// The row of order n.
    pub fn row(&self, n: usize) -> Option<&OrderRow> {
        self.rows.iter().find(|r| r.n == n)
    }

    /// The model of order n fitted on trial `trial`.
    pub fn model(&self, n: usize, trial: usize) -> Option<&Model> {
        let i = self.rows.iter().position(|r| r.n == n)?;
        self.cells.get(i)?.get(trial)?.as_ref().map(|c| &c.model)
    }
}

/// Build the table from given datasets (one per trial).
pub fn order_table(
    spec: &TableSpec,
    trials: &[Dataset],
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<OrderTable, IdentError> {
    let single;
    let spec = match spec.shape {
        Some((na, ..)) => {
            single = TableSpec {
                orders: vec![na],
                ..spec.clone()
            };
            &single
        }
        None => spec,
    };
    if spec.orders.is_empty() || trials.is_empty() {
        return Err(IdentError::EmptyTable);
    }
    if spec.shape.is_none() {
        for &n in &spec.orders {
            data::check_order("n", n, 1, MAX_ORDER)?;
        }
    }
    let nk = match spec.nk {
        Some(nk) => nk,
        None => estimate_common_delay(spec, trials)?,
    };
    let est_range = spec
        .estimation
        .clone()
        .unwrap_or_else(|| data::default_range(&trials[0]));
    let total = spec.orders.len() * trials.len();
    let done = AtomicUsize::new(0);
    // Cells are scheduled from the highest order down (the costliest first, so the cheap
    // ones fill the end and both threads finish together), then put back in (order, trial)
    // order.
    let mut cells: Vec<Result<Cell, IdentError>> = (0..total)
        .into_par_iter()
        .map(|rev| {
            let idx = total - 1 - rev;
            let (oi, trial) = (idx / trials.len(), idx % trials.len());
            let n = spec.orders[oi];
            let r = cell(spec, n, nk, trial, &trials[trial], &est_range);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(Progress {
                done: d,
                total,
                n,
                trial,
            });
            r
        })
        .collect();
    cells.reverse();
    let mut grid: Vec<Vec<Result<Cell, IdentError>>> = Vec::new();
    let mut it = cells.into_iter();
    for _ in &spec.orders {
        grid.push(it.by_ref().take(trials.len()).collect());
    }
    let rows = summarise(spec, nk, &grid, trials.len());
    let n_est = grid
        .iter()
        .flatten()
        .find_map(|c| c.as_ref().ok().map(|c| c.est.n))
        .unwrap_or(est_range.len());
    let recommended = recommend(&rows, n_est);
    Ok(OrderTable {
        structure: spec.structure,
        nc_mode: spec.nc_mode,
        detrend: spec.detrend,
        nk,
        trials: trials.len(),
        estimation: est_range,
        validation: spec.validation.clone(),
        rows,
        recommended,
        cells: grid
            .into_iter()
            .map(|r| r.into_iter().map(Result::ok).collect())
            .collect(),
    })
}

/// Build the table from `n_trials` trials produced by `make_trial(index)` (e.g. a PRBS seed
/// run on the plant); trials are generated in parallel, in index order.
pub fn order_table_with<E: std::fmt::Display>(
    spec: &TableSpec,
    n_trials: usize,
    make_trial: &(dyn Fn(usize) -> Result<Dataset, E> + Sync),
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<OrderTable, IdentError> {
    let trials: Vec<Dataset> = (0..n_trials)
        .into_par_iter()
        .map(|i| {
            make_trial(i).map_err(|e| IdentError::Trial {
                index: i,
                msg: e.to_string(),
            })
        })
        .collect::<Result<_, _>>()?;
    order_table(spec, &trials, progress)
}

fn estimate_common_delay(spec: &TableSpec, trials: &[Dataset]) -> Result<usize, IdentError> {
    let mut votes: BTreeMap<usize, usize> = BTreeMap::new();
    for ds in trials {
        let opts = DelayOptions {
            range: spec.estimation.clone(),
            detrend: spec.detrend,
            ..DelayOptions::default()
        };
        let d = delay::estimate_delay(ds, &opts)?;
        *votes.entry(d.nk).or_default() += 1;
    }
    let best = votes.values().copied().max().unwrap_or(0);
    Ok(votes
        .into_iter()
        .find(|&(_, v)| v == best)
        .map(|(k, _)| k)
        .unwrap_or(0))
}

fn cell(
    spec: &TableSpec,
    n: usize,
    nk: usize,
    trial: usize,
    ds: &Dataset,
    est_range: &Range<usize>,
) -> Result<Cell, IdentError> {
    let model = spec.fit(n, nk, ds)?;
    let w = data::window(ds, Some(est_range.clone()), false, model.offsets())?;
    let eps = criteria::prediction_errors(&model, &w.u, &w.y);
    let est = criteria::scores_with_errors(&model, &w, &eps)?;
    let val = match (&spec.validation_data, &spec.validation) {
        (Some(vd), r) => {
            let r = r.clone().unwrap_or_else(|| data::default_range(vd));
            Some(criteria::scores(&model, vd, r)?)
        }
        (None, Some(r)) => Some(criteria::scores(&model, ds, r.clone())?),
        (None, None) => None,
    };
    let pz = validation::poles_zeros(&model)?;
    let canc = validation::cancellations(&pz, validation::CANCELLATION_DISTANCE);
    Ok(Cell {
        trial,
        stable: validation::q_inv_stable(&model.a),
        min_phase: validation::q_inv_stable(&model.c),
        cancellations: canc.len(),
        white: validation::ljung_box(&eps).white,
        model,
        est,
        val,
    })
}

fn summarise(
    spec: &TableSpec,
    nk: usize,
    grid: &[Vec<Result<Cell, IdentError>>],
    n_trials: usize,
) -> Vec<OrderRow> {
    // Per-trial picks across orders (fixed order: first minimum wins).
    let mut picks = vec![Picks::default(); spec.orders.len()];
    for t in 0..n_trials {
        let pick = |key: &dyn Fn(&Cell) -> Option<f64>, maximise: bool| {
            let mut best: Option<(usize, f64)> = None;
            for (oi, row) in grid.iter().enumerate() {
                if let Some(v) = row[t].as_ref().ok().and_then(key) {
                    let better = match best {
                        None => true,
                        Some((_, b)) => {
                            if maximise {
                                v > b
                            } else {
                                v < b
                            }
                        }
                    };
                    if better {
                        best = Some((oi, v));
                    }
                }
            }
            best.map(|(oi, _)| oi)
        };
        if let Some(oi) = pick(&|c| Some(c.est.aic), false) {
            picks[oi].aic += 1;
        }
        if let Some(oi) = pick(&|c| Some(c.est.bic), false) {
            picks[oi].bic += 1;
        }
        if let Some(oi) = pick(&|c| Some(c.est.fpe), false) {
            picks[oi].fpe += 1;
        }
        if let Some(oi) = pick(&|c| c.val.and_then(|v| v.fit), true) {
            picks[oi].val_fit += 1;
        }
    }
    spec.orders
        .iter()
        .enumerate()
        .map(|(oi, &n)| {
            let (na, nb, nc) = spec.orders_of(n);
            let ok: Vec<&Cell> = grid[oi].iter().filter_map(|c| c.as_ref().ok()).collect();
            let error = grid[oi]
                .iter()
                .find_map(|c| c.as_ref().err().map(|e| e.to_string()));
            let col = |f: &dyn Fn(&Cell) -> Option<f64>| {
                Stat::of(&ok.iter().filter_map(|c| f(c)).collect::<Vec<_>>())
            };
            let fitted = ok.len();
            let white_trials = ok.iter().filter(|c| c.white).count();
            OrderRow {
                n,
                na,
                nb,
                nc,
                nk,
                fitted,
                failures: n_trials - fitted,
                error,
                not_converged: ok
                    .iter()
                    .filter(|c| c.model.estimation.as_ref().is_some_and(|e| !e.converged))
                    .count(),
                aic: col(&|c| Some(c.est.aic)),
                bic: col(&|c| Some(c.est.bic)),
                fpe: col(&|c| Some(c.est.fpe)),
                rmse: col(&|c| Some(c.est.rmse)),
                fit: col(&|c| c.est.fit),
                val_rmse: col(&|c| c.val.map(|v| v.rmse)),
                val_fit: col(&|c| c.val.and_then(|v| v.fit)),
                stable: fitted > 0 && ok.iter().all(|c| c.stable && c.min_phase),
                cancellations: ok.iter().map(|c| c.cancellations).max().unwrap_or(0),
                cancellation_trials: ok.iter().filter(|c| c.cancellations > 0).count(),
                white: fitted > 0 && 2 * white_trials > fitted,
                white_trials,
                picks: picks[oi],
            }
        })
        .collect()
}

fn flags(r: &OrderRow) -> String {
    let mut f = Vec::new();
    if !r.stable {
        f.push("unstable".to_string());
    }
    if r.cancellation_trials * 2 > r.fitted {
        f.push(format!(
            "{} near pole-zero cancellation(s)",
            r.cancellations
        ));
    }
    if !r.white {
        f.push("residuals not white".to_string());
    }
    if r.failures > 0 {
        f.push(format!("{} failed fit(s)", r.failures));
    }
    if f.is_empty() {
        "clean".into()
    } else {
        f.join(", ")
    }
}

/// A predicate on a table row.
type RowTest<'a> = dyn Fn(&OrderRow) -> bool + 'a;

/// The recommendation rule of the module header; `n_est` is N of the estimation rows.
pub fn recommend(rows: &[OrderRow], n_est: usize) -> Option<Recommendation> {
    let bic = |r: &OrderRow| r.bic.map(|s| s.mean);
    let aic = |r: &OrderRow| r.aic.map(|s| s.mean);
    let best_by = |key: &dyn Fn(&OrderRow) -> Option<f64>| {
        rows.iter()
            .filter_map(|r| key(r).map(|v| (r, v)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    };
    let (best_bic_row, _) = best_by(&bic)?;
    let best_aic_row = best_by(&aic).map(|(r, _)| r);
    let margin = BIC_MARGIN_PER_SAMPLE * n_est as f64;
    let clean_canc = |r: &OrderRow| r.cancellation_trials * 2 <= r.fitted;
    let base = |r: &OrderRow| r.failures == 0 && r.stable && bic(r).is_some();
    let tiers: [(&str, &RowTest<'_>); 4] = [
        (
            "stable, without near cancellations, with white residuals",
            &|r| base(r) && clean_canc(r) && r.white,
        ),
        (
            "stable, without near cancellations (whiteness dropped: no such order has white residuals)",
            &|r| base(r) && clean_canc(r),
        ),
        (
            "stable (cancellation test dropped: every stable order shows near cancellations)",
            &|r| base(r),
        ),
        ("fitted (no order is stable in every trial)", &|r| {
            bic(r).is_some()
        }),
    ];
    let (chosen, best_adm, why) = tiers.iter().find_map(|(why, ok)| {
        let adm: Vec<&OrderRow> = rows.iter().filter(|r| ok(r)).collect();
        let best = adm
            .iter()
            .filter_map(|r| bic(r).map(|v| (*r, v)))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let chosen = adm
            .iter()
            .filter(|r| bic(r).is_some_and(|v| v <= best.1 + margin))
            .min_by_key(|r| r.n)?;
        Some((*chosen, best, *why))
    })?;
    let (best_bic_adm_row, best_bic) = best_adm;
    let mut reason = format!(
        "n = {}: the lowest order within {:.0} (= {}·N) of the best mean BIC {:.1} (n = {}) among the orders that are {}",
        chosen.n, margin, BIC_MARGIN_PER_SAMPLE, best_bic, best_bic_adm_row.n, why
    );
    if let Some(r) = best_aic_row.filter(|r| r.n != chosen.n) {
        reason.push_str(&format!("; AIC prefers n = {} ({})", r.n, flags(r)));
    }
    if best_bic_row.n != chosen.n {
        reason.push_str(&format!(
            "; BIC prefers n = {} ({})",
            best_bic_row.n,
            flags(best_bic_row)
        ));
    }
    if let Some(v) = chosen.val_fit {
        reason.push_str(&format!("; validation fit {:.1} %", v.mean));
    }
    Some(Recommendation {
        n: chosen.n,
        reason,
    })
}
