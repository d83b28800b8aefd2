//! The Identify and Validate steps: the order table job, choosing a row's model, and the
//! validation view of the chosen model.
//!
//! Trials: trial 0 is the session's dataset; for a generated dataset, trials 1… rerun the
//! same design with seeds seed+1, seed+2, … on the session's finger (an imported dataset has
//! one trial). Rows: estimation on the first `estimation_fraction` of the rows after the
//! warm-up, validation (fresh data) on the rest. The chosen model is the selected order refit
//! on trial 0 by the exact likelihood, as `softpid identify` reports it.

use std::ops::Range;

use super::{App, JobKind, JobOutput, Level, Step};
use crate::experiment::Dataset;
use crate::ident::order_table::{self, NcMode, TableSpec};
use crate::ident::validation::{self, Report};
use crate::ident::{Model, Structure};

/// The Validate step's view of the chosen model.
#[derive(Debug, Clone, Default)]
pub struct ValidateView {
    /// The validation report on fresh data (or on the estimation rows without a split).
    pub report: Option<Report>,
    /// The rows are fresh data (not used for estimation).
    pub fresh: bool,
    /// Bode magnitude (log10 ω in rad/s, dB).
    pub mag: Vec<(f64, f64)>,
    /// Bode phase (log10 ω, degrees).
    pub phase: Vec<(f64, f64)>,
    /// Residual autocorrelation (lag, value).
    pub acf: Vec<(f64, f64)>,
    /// Input–residual cross-correlation (lag, value).
    pub ccf: Vec<(f64, f64)>,
    /// Why validation failed.
    pub error: Option<String>,
}

/// Estimation and validation rows of `ds` for an estimation fraction (the session
/// pipeline's split, so the app and `softpid run` agree).
pub fn split_rows(ds: &Dataset, fraction: f64) -> (Range<usize>, Option<Range<usize>>) {
    crate::session::pipeline::split_rows(ds.len(), ds.warmup, fraction)
}

impl ValidateView {
    /// Validate `m` on `ds` with the session's split.
    pub fn compute(m: &Model, ds: &Dataset, fraction: f64) -> Self {
        let (est, val) = split_rows(ds, fraction);
        let fresh = val.is_some();
        let range = val.unwrap_or(est);
        match validation::validate(m, ds, range) {
            Ok(r) => {
                let f = &r.frequency;
                let lw = |w: f64| w.max(1e-12).log10();
                let mag =
                    f.w.iter()
                        .zip(&f.mag_db)
                        .filter(|(_, v)| v.is_finite())
                        .map(|(w, v)| (lw(*w), *v))
                        .collect();
                let phase =
                    f.w.iter()
                        .zip(&f.phase_deg)
                        .filter(|(_, v)| v.is_finite())
                        .map(|(w, v)| (lw(*w), *v))
                        .collect();
                let corr = |c: &validation::Correlation| {
                    c.lags
                        .iter()
                        .zip(&c.values)
                        .map(|(l, v)| (*l as f64, *v))
                        .collect()
                };
                ValidateView {
                    mag,
                    phase,
                    acf: corr(&r.acf),
                    ccf: corr(&r.ccf),
                    report: Some(r),
                    fresh,
                    error: None,
                }
            }
            Err(e) => ValidateView {
                error: Some(e.to_string()),
                ..ValidateView::default()
            },
        }
    }
}

impl App {
    fn table_spec(&self, ds: &Dataset) -> TableSpec {
        crate::session::pipeline::table_spec(&self.session, ds)
    }

    /// Start the order-table job (then the exact refit of the recommended order).
    pub(crate) fn run_identify(&mut self) {
        let Some(ds) = self.session.experiment.dataset.clone() else {
            self.say(Level::Error, "no dataset yet: run the experiment in step 2");
            return;
        };
        let st = self.session.identification.settings.clone();
        if st.min_order < 1 || st.max_order < st.min_order {
            self.say(Level::Error, "orders: need 1 ≤ min ≤ max");
            return;
        }
        let spec = self.table_spec(&ds);
        let snapshot = self.session.clone();
        let chosen = st.order;
        self.spawn(JobKind::Identify, 0, move |ctx| {
            ctx.progress(0.0, format!("{} trial(s)", st.trials.max(1)));
            let trials =
                crate::session::pipeline::trial_datasets(&snapshot).map_err(|e| e.to_string())?;
            let progress = |p: order_table::Progress| {
                ctx.progress(
                    0.95 * p.done as f64 / p.total.max(1) as f64,
                    format!(
                        "fitted {}/{} (n = {}, trial {})",
                        p.done, p.total, p.n, p.trial
                    ),
                );
            };
            let mut table =
                order_table::order_table(&spec, &trials, &progress).map_err(|e| e.to_string())?;
            let n = match chosen.filter(|n| table.row(*n).is_some()) {
                Some(n) => n,
                None => table
                    .recommended
                    .as_ref()
                    .map(|r| r.n)
                    .ok_or("no order could be fitted")?,
            };
            ctx.progress(0.97, format!("refitting n = {n} (exact likelihood)"));
            let model = refit(&spec, n, table.nk, &ds)?;
            sanitise_table(&mut table);
            Ok(JobOutput::Table(Box::new(table), n, Box::new(model)))
        });
    }

    /// Choose the model of table row `n` (refit in the background).
    pub(crate) fn choose_order(&mut self, n: usize) {
        self.session.identification.settings.order = Some(n);
        let (Some(ds), Some(t)) = (
            self.session.experiment.dataset.clone(),
            &self.session.identification.order_table,
        ) else {
            return;
        };
        let spec = self.table_spec(&ds);
        let nk = t.nk;
        self.spawn(JobKind::Identify, 0, move |ctx| {
            ctx.progress(0.2, format!("refitting n = {n} (exact likelihood)"));
            let m = refit(&spec, n, nk, &ds)?;
            Ok(JobOutput::Model(n, Box::new(m)))
        });
    }

    /// A model for the design: into the session, Tune and Validate refreshed.
    pub(crate) fn model_chosen(&mut self, n: usize, m: Model) {
        self.chosen_order = Some(n);
        self.use_model(m);
        self.refresh_validate();
        self.complete(Step::Identify);
        self.say(Level::Info, format!("model of order {n} chosen"));
    }

    /// Recompute the validation view of the session's model.
    pub(crate) fn refresh_validate(&mut self) {
        self.validate_view = match (
            &self.session.identification.model,
            &self.session.experiment.dataset,
        ) {
            (Some(m), Some(ds)) => Some(ValidateView::compute(
                m,
                ds,
                self.session.identification.settings.estimation_fraction,
            )),
            _ => None,
        };
    }

    /// Index of the first table row in the Identify list.
    pub fn identify_rows_start(&self) -> usize {
        self.fields(Step::Identify).len()
    }

    /// Structure name.
    pub fn structure_name(s: Structure) -> &'static str {
        match s {
            Structure::Arx => "arx",
            Structure::Armax => "armax",
        }
    }

    /// nc rule name.
    pub fn nc_mode_name(m: NcMode) -> &'static str {
        match m {
            NcMode::Equal => "nc = n",
            NcMode::One => "nc = 1",
        }
    }
}

use crate::session::pipeline::{refit, sanitise_table};
