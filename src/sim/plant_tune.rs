//! Tuning on the plant: a derivative-free search (Nelder–Mead, [`crate::control::optimise`])
//! over a controller's gains whose cost is the worst-case ramp RMSE on the finger and whose
//! constraints are the plant checks, started from a qualified design.
//!
//! Parameters: x = (ln(kp/kp₀), ln(ki/ki₀), ln(kd/kd₀)) for the gains of the start design
//! that are non-zero (a zero gain stays zero: the structure is kept), initial simplex step
//! 0.25 (±28 %). The structure (discretisations, limits, dead-band, feed-forward) is the
//! start design's.
//!
//! Cost of a point (cm): the three runs of [`super::qualify`] (thesis ramp with hold and step,
//! contact and step down, step from the top) on the nominal finger and on every noise-free
//! plant case of [`super::qualify::qualification_set`], in parallel; the worst ramp RMSE after
//! the first flip when every plant passes every check and the loop is stable on every design
//! model, otherwise 1 + that worst RMSE (a penalty above any feasible cost, so the search
//! returns to the feasible region). The noise cases are left to the qualification the result
//! goes through as a candidate like any other before it can be recommended.
//!
//! [`PLANT_TUNE_ITERATIONS`] Nelder–Mead iterations (about 1.5 cost evaluations each).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::SimError;
use super::evaluate::FingerSetup;
use super::qualify::{case_setup, qualification_set, run_plant};
use crate::control::optimise::nelder_mead;
use crate::control::robust::robust_check;
use crate::control::{Pid, PidConfig, Tf};

/// Nelder–Mead iterations of the plant tuning.
pub const PLANT_TUNE_ITERATIONS: usize = 14;

/// The result of [`tune_on_plant`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantTuned {
    /// The tuned controller (the start design's structure, new gains).
    pub config: PidConfig,
    /// Cost of the start design, cm (see the module header).
    pub start_cost: f64,
    /// Cost of the tuned design, cm (≤ `start_cost`).
    pub cost: f64,
    /// Cost evaluations made.
    pub evaluations: usize,
}

/// The cost of `cfg` (module header) on `setup`'s finger and the noise-free cases.
pub fn plant_cost(setup: &FingerSetup, cfg: &PidConfig, models: &[Tf]) -> Result<f64, SimError> {
    let pid = Pid::new(cfg.clone())?;
    let mut feasible = robust_check(&pid, models).is_ok_and(|r| r.n_stable == r.n_models);
    let cases: Vec<_> = qualification_set(setup)
        .into_iter()
        .filter(|c| !c.noisy)
        .collect();
    let runs: Vec<Result<(f64, bool), SimError>> = std::iter::once(None)
        .chain(cases.iter().map(Some))
        .collect::<Vec<_>>()
        .par_iter()
        .map(|c| {
            let s = match c {
                None => setup.clone(),
                Some(c) => case_setup(setup, c)?,
            };
            let r = run_plant(&s, &pid)?;
            Ok((r.thesis.after_first_flip.rmse, r.passes()))
        })
        .collect();
    let mut worst = 0.0_f64;
    for r in runs {
        let (rmse, ok) = r?;
        worst = worst.max(rmse);
        feasible &= ok;
    }
    Ok(if feasible { worst } else { 1.0 + worst })
}

/// Nelder–Mead on [`plant_cost`] from `start` (module header); `models` are the design
/// models the loop must stay stable on.
pub fn tune_on_plant(
    setup: &FingerSetup,
    start: &PidConfig,
    models: &[Tf],
) -> Result<PlantTuned, SimError> {
    let base = [start.kp, start.ki, start.kd];
    let free: Vec<usize> = (0..3).filter(|&i| base[i] != 0.0).collect();
    let at = |x: &[f64]| {
        let mut g = base;
        for (j, &i) in free.iter().enumerate() {
            g[i] = base[i] * x[j].exp();
        }
        PidConfig {
            kp: g[0],
            ki: g[1],
            kd: g[2],
            ..start.clone()
        }
    };
    let start_cost = plant_cost(setup, start, models)?;
    let mut evaluations = 1;
    let mut error: Option<SimError> = None;
    let (x, cost) = nelder_mead(
        &mut |x| {
            evaluations += 1;
            match plant_cost(setup, &at(x), models) {
                Ok(c) => c,
                Err(e) => {
                    error.get_or_insert(e);
                    f64::INFINITY
                }
            }
        },
        &vec![0.0; free.len()],
        0.25,
        PLANT_TUNE_ITERATIONS,
    );
    if let Some(e) = error
        && !cost.is_finite()
    {
        return Err(e);
    }
    // Never worse than the start (Nelder–Mead keeps its best vertex, which may be x0).
    let (config, cost) = if cost < start_cost {
        (at(&x), cost)
    } else {
        (start.clone(), start_cost)
    };
    Ok(PlantTuned {
        config,
        start_cost,
        cost,
        evaluations,
    })
}
