//! Optimising tuner: minimise the tracking RMSE (√(ISE/N)) of the closed loop on the model
//! subject to closed-loop stability and Ms ≤ `ms_max` — on the model alone, or on the worst
//! case over a set of models (robust tuning, see [`super::robust`]).
//!
//! Search: a small Nelder–Mead (reflection 1, expansion 2, contraction ½, shrink ½) in
//! log-gains ln kp, ln ki, ln kd, with gains that are zero in the start kept at zero (a PI
//! start stays PI); infeasible points cost +∞, so every accepted vertex is feasible and
//! the result is never worse than a feasible start. Starts: the given gains and a lattice
//! of scaled copies (overall ×e^{0, ±0.3, −0.7, −1.4, −2.1}, integral gain ×e^{0, −0.7, −1.6});
//! the three best feasible ones each run Nelder–Mead capped at `max_iter` iterations. The Ms constraint is evaluated
//! exactly ([`super::margins::max_sensitivity`]), stability by Schur–Cohn.
//!
//! [`tradeoff`] repeats the search over a list of Ms bounds: the Pareto view
//! Ms bound → best RMSE.

use serde::{Deserialize, Serialize};

use super::ControlError;
use super::margins::max_sensitivity;
use super::pid::Pid;
use super::response::thesis_ramp;
use super::tf::Tf;
use super::tuning::Gains;
use crate::poly::roots::is_schur_stable;

/// What the tuner minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// RMSE against the thesis ramp (30 s, 0.1 cm/s, flips every 5 s).
    Ramp,
    /// RMSE against a unit step over 5 s.
    Step,
}

/// Options of [`optimise`].
#[derive(Debug, Clone, PartialEq)]
pub struct OptimiseOptions {
    /// Upper bound on the maximum sensitivity.
    pub ms_max: f64,
    /// Objective.
    pub objective: Objective,
    /// Nelder–Mead iterations per start.
    pub max_iter: usize,
    /// Extra plants that must also be stable with Ms ≤ `ms_max` (robust constraint).
    pub robust_set: Vec<Tf>,
}

impl OptimiseOptions {
    /// Ramp objective, 250 iterations per start, no robust set.
    pub fn new(ms_max: f64) -> Self {
        Self {
            ms_max,
            objective: Objective::Ramp,
            max_iter: 250,
            robust_set: Vec::new(),
        }
    }
}

/// Result of [`optimise`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OptimiseResult {
    /// Best gains found.
    pub gains: Gains,
    /// Their tracking RMSE on the model.
    pub rmse: f64,
    /// Their Ms on the model.
    pub ms: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
}

struct Problem<'a> {
    template: &'a Pid,
    plant: &'a Tf,
    opt: &'a OptimiseOptions,
    reference: Vec<f64>,
    mask: [bool; 3],
    evals: usize,
}

impl Problem<'_> {
    fn gains(&self, x: &[f64]) -> Gains {
        let mut g = [0.0; 3];
        let mut j = 0;
        for (i, gi) in g.iter_mut().enumerate() {
            if self.mask[i] {
                *gi = x[j].exp();
                j += 1;
            }
        }
        Gains {
            kp: g[0],
            ki: g[1],
            kd: g[2],
        }
    }

    /// (rmse, ms) or None if infeasible.
    fn eval_gains(&mut self, g: Gains) -> Option<(f64, f64)> {
        self.evals += 1;
        let pid = self.template.with_gains(g).ok()?;
        let c = pid.tf().ok()?;
        let l = c.series(self.plant).ok()?;
        let cl = l.den() + l.num();
        if !is_schur_stable(&cl) {
            return None;
        }
        let (ms, _) = max_sensitivity(l.num(), l.den()).ok()??;
        if ms > self.opt.ms_max * (1.0 + 1e-9) {
            return None;
        }
        for p in &self.opt.robust_set {
            let lr = c.series(p).ok()?;
            if !is_schur_stable(&(lr.den() + lr.num())) {
                return None;
            }
            let (m, _) = max_sensitivity(lr.num(), lr.den()).ok()??;
            if m > self.opt.ms_max * (1.0 + 1e-9) {
                return None;
            }
        }
        let y = l.unity_feedback().ok()?.simulate(&self.reference).ok()?;
        let n = y.len().max(1) as f64;
        let ise: f64 = self
            .reference
            .iter()
            .zip(&y)
            .map(|(r, y)| (r - y).powi(2))
            .sum();
        let rmse = (ise / n).sqrt();
        rmse.is_finite().then_some((rmse, ms))
    }

    fn cost(&mut self, x: &[f64]) -> f64 {
        let g = self.gains(x);
        self.eval_gains(g).map_or(f64::INFINITY, |v| v.0)
    }
}

/// Nelder–Mead minimisation of `f` from `x0` with initial step `step`, `max_iter` iterations.
pub fn nelder_mead(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: f64,
    max_iter: usize,
) -> (Vec<f64>, f64) {
    let n = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((x0.to_vec(), f(x0)));
    for i in 0..n {
        let mut x = x0.to_vec();
        x[i] += step;
        let fx = f(&x);
        simplex.push((x, fx));
    }
    for _ in 0..max_iter {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[n].1);
        let size = simplex
            .iter()
            .skip(1)
            .map(|(x, _)| {
                x.iter()
                    .zip(&simplex[0].0)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        if size < 1e-6 || (worst.is_finite() && (worst - best).abs() <= 1e-12 * best.abs()) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|(x, _)| x[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            centroid
                .iter()
                .zip(&simplex[n].0)
                .map(|(c, w)| c + t * (c - w))
                .collect()
        };
        let xr = along(1.0);
        let fr = f(&xr);
        if fr < simplex[0].1 {
            let xe = along(2.0);
            let fe = f(&xe);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let (xc, fc) = if fr < simplex[n].1 {
                let x = along(0.5);
                let v = f(&x);
                (x, v)
            } else {
                let x = along(-0.5);
                let v = f(&x);
                (x, v)
            };
            if fc < simplex[n].1.min(fr) {
                simplex[n] = (xc, fc);
            } else {
                let x0b = simplex[0].0.clone();
                for s in simplex.iter_mut().skip(1) {
                    let x: Vec<f64> =
                        s.0.iter()
                            .zip(&x0b)
                            .map(|(a, b)| b + 0.5 * (a - b))
                            .collect();
                    let v = f(&x);
                    *s = (x, v);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, v) = simplex.swap_remove(0);
    (x, v)
}

/// Minimise the tracking RMSE of `template`'s structure (discretisation, extra integrator)
/// on `plant` from `start` (and scaled copies), subject to stability and Ms ≤ `ms_max`.
/// Errors when no start is feasible.
pub fn optimise(
    template: &Pid,
    plant: &Tf,
    start: Gains,
    opt: &OptimiseOptions,
) -> Result<OptimiseResult, ControlError> {
    let ts = plant.ts();
    let reference = match opt.objective {
        Objective::Ramp => thesis_ramp(ts),
        Objective::Step => vec![1.0; (5.0 / ts).round() as usize + 1],
    };
    let mask = [start.kp > 0.0, start.ki > 0.0, start.kd > 0.0];
    if !mask.iter().any(|m| *m) {
        return Err(ControlError::InvalidParameter {
            name: "kp",
            value: start.kp,
            why: "the optimiser needs at least one positive start gain",
        });
    }
    let mut pb = Problem {
        template,
        plant,
        opt,
        reference,
        mask,
        evals: 0,
    };
    let base: Vec<f64> = [start.kp, start.ki, start.kd]
        .iter()
        .zip(mask)
        .filter(|(_, m)| *m)
        .map(|(g, _)| g.ln())
        .collect();
    // Starts: the gains themselves and a small lattice of scaled copies (overall scale,
    // and the integral gain alone); the three best feasible ones seed Nelder–Mead.
    let mut seeds: Vec<(Vec<f64>, f64)> = Vec::new();
    for s_all in [0.0, -0.3, 0.3, -0.7, -1.4, -2.1] {
        for s_i in [0.0, -0.7, -1.6] {
            let mut x0: Vec<f64> = base.iter().map(|v| v + s_all).collect();
            if mask[1] && s_i != 0.0 {
                let idx = usize::from(mask[0]);
                x0[idx] += s_i;
            } else if s_i != 0.0 {
                continue;
            }
            let c = pb.cost(&x0);
            if c.is_finite() {
                seeds.push((x0, c));
            }
        }
    }
    seeds.sort_by(|a, b| a.1.total_cmp(&b.1));
    seeds.truncate(3);
    let mut best: Option<(Vec<f64>, f64)> = None;
    for (x0, _) in seeds {
        let (x, v) = nelder_mead(&mut |x| pb.cost(x), &x0, 0.25, opt.max_iter);
        if best.as_ref().is_none_or(|b| v < b.1) {
            best = Some((x, v));
        }
    }
    let (x, _) = best.ok_or(ControlError::InvalidParameter {
        name: "ms_max",
        value: opt.ms_max,
        why: "no start point is stable with Ms below this bound",
    })?;
    let gains = pb.gains(&x);
    let (rmse, ms) = pb.eval_gains(gains).ok_or(ControlError::InvalidParameter {
        name: "ms_max",
        value: opt.ms_max,
        why: "the optimum found is not feasible",
    })?;
    Ok(OptimiseResult {
        gains,
        rmse,
        ms,
        evaluations: pb.evals,
    })
}

/// The trade-off curve: for each Ms bound, the best result found (`None` if infeasible).
pub fn tradeoff(
    template: &Pid,
    plant: &Tf,
    start: Gains,
    ms_bounds: &[f64],
    opt: &OptimiseOptions,
) -> Vec<(f64, Option<OptimiseResult>)> {
    ms_bounds
        .iter()
        .map(|&m| {
            let o = OptimiseOptions {
                ms_max: m,
                ..opt.clone()
            };
            (m, optimise(template, plant, start, &o).ok())
        })
        .collect()
}
