//! Grey-box calibration: the finger definition's physical parameters fitted to data measured
//! on the plant by simulation-error minimisation on the nonlinear finger
//! (docs/architecture.md §3.13).
//!
//! **Model.** The data's input u_k (actuation units) is replayed on the finger with the
//! parameters θ (zero-order hold, the finger's own sub-steps, noise-free), giving ŷ_k(θ) (ΔR,
//! cm). The run starts where the data starts: from the finger at rest at u₀ when the first
//! sample lies nearer the rest ΔR at u₀ than the straight finger's, else from the straight
//! finger (a fresh start, as `experiment` runs it).
//!
//! **Cost.** V(θ) = ½ Σ e_k², e_k = y_k − ŷ_k(θ) over the rows after each dataset's warm-up,
//! all datasets stacked.
//!
//! **Parameters** ([`Param`]): a joint-stiffness scale s (kᵢ = s·kᵢ,nominal), a stiffness
//! slope a along the finger (kᵢ ·= 1 + a·(xᵢ − ½), xᵢ = i/(N − 1), optional), the Coulomb
//! friction bound (every joint), viscous damping, the actuation gain, the pressure lag τ (s),
//! the input dead time d (s, `actuation.delay`), the neutral angle (rad) and the tip mass (kg).
//! Link count, lengths and masses stay as defined. Each lives in a box [lo, hi] and is
//! searched in z with θ = lo + (hi − lo)·σ(z), σ the logistic function, so every step stays
//! inside the bounds.
//!
//! **Tip mass.** PyBullet's merged-link inertia (which the finger reproduces) jumps as soon
//! as a tip exists, so with the tip mass among the parameters the search runs twice, without
//! a tip and with one of at least 0.5 g, and keeps the better fit. Near an end of its box a
//! parameter is that end exactly (the model switches paths at zero lag, damping, dead time).
//!
//! **Search.** Levenberg–Marquardt on z (damping λ·diag(JᵀJ), λ ×10 on a rejected step, ÷3
//! on an accepted one; stop when the relative cost decrease over an accepted step is below
//! 1e-6, the step below 1e-7, or after [`CalibrationOptions::max_iterations`]), the Jacobian by
//! forward differences (step 1e-3 of the box in θ; for the dead time two sub-steps, since the
//! simulated input switches on the sub-step grid), its columns in parallel. Multi-start: from
//! the nominal values and from [`CalibrationOptions::starts`] − 1 deterministic points spread
//! over the box (a fixed low-discrepancy sequence), the best result kept.
//!
//! **Uncertainty.** σ² = 2V/(N − p) (the residual variance), cov(θ) = σ²(J_θᵀJ_θ)⁻¹ with J_θ the Jacobian in θ at the optimum; the standard
//! deviations are √diag and the correlations cov_ij/(σ_i σ_j). A pair with |ρ| ≥
//! [`CORRELATION_WARN`] is reported as one the data cannot separate.
//!
//! **Experiment** ([`calibration_input`]): a staircase across the range and a fast PRBS, so
//! that the statics and the first mode separate stiffness, gain and mass; a PRBS about one
//! operating point alone leaves the stiffness and the gain correlated (|ρ| ≈ 0.99), which the
//! warnings say.
//!
//! **Noise.** The twin's measurement noise comes from the data's plateaus (the median over
//! the last 0.5 s of every run of ≥ 1 s at a constant input after the warm-up, where the
//! friction holds the finger still: the spread of y there is the sensor's), else from the white part of the residual,
//! rms(e_k − e_{k−1})/√2; a model error is not mistaken for noise.
//!
//! **Fit.** NRMSE fit = 100·(1 − ‖y − ŷ‖/‖y − ȳ‖) % per dataset (and on held-out data,
//! [`held_out_fit`]).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{BadValue, SimError};
use crate::experiment::Dataset;
use crate::plant::{Finger, FingerDef, PerJoint, Plant, SimSettings};

/// |correlation| from which two fitted parameters are reported as not separable by the data.
pub const CORRELATION_WARN: f64 = 0.95;

/// A physical parameter of the finger that calibration can fit (see the module header).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// Joint-stiffness scale s (1 = the nominal stiffness).
    StiffnessScale,
    /// Stiffness slope a along the finger (0 = the nominal profile).
    StiffnessSlope,
    /// Coulomb friction bound of every joint (sim units).
    Friction,
    /// Viscous damping of every joint (sim units).
    ViscousDamping,
    /// Actuation gain (torque per input unit).
    Gain,
    /// First-order pressure lag τ (s).
    Lag,
    /// Input dead time d (s).
    Delay,
    /// Neutral angle of every joint (rad).
    NeutralAngle,
    /// Tip mass (kg).
    TipMass,
}

impl Param {
    /// Every parameter, in the order of the tables.
    pub const ALL: [Param; 9] = [
        Param::StiffnessScale,
        Param::StiffnessSlope,
        Param::Friction,
        Param::ViscousDamping,
        Param::Gain,
        Param::Lag,
        Param::Delay,
        Param::NeutralAngle,
        Param::TipMass,
    ];

    /// The default set: all but the stiffness slope and the neutral angle (which a PRBS about
    /// one operating point hardly separates from the scale and the gain).
    pub const DEFAULT: [Param; 7] = [
        Param::StiffnessScale,
        Param::Friction,
        Param::ViscousDamping,
        Param::Gain,
        Param::Lag,
        Param::Delay,
        Param::TipMass,
    ];

    /// The name shown and taken by `--params`.
    pub fn name(self) -> &'static str {
        match self {
            Param::StiffnessScale => "stiffness",
            Param::StiffnessSlope => "stiffness-slope",
            Param::Friction => "friction",
            Param::ViscousDamping => "damping",
            Param::Gain => "gain",
            Param::Lag => "lag",
            Param::Delay => "delay",
            Param::NeutralAngle => "neutral-angle",
            Param::TipMass => "tip-mass",
        }
    }

    /// The parameter named `name` ([`Param::name`]).
    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Its unit in words.
    pub fn unit(self) -> &'static str {
        match self {
            Param::StiffnessScale | Param::StiffnessSlope => "× nominal",
            Param::Friction | Param::ViscousDamping => "sim units",
            Param::Gain => "torque per input unit",
            Param::Lag | Param::Delay => "s",
            Param::NeutralAngle => "rad",
            Param::TipMass => "kg",
        }
    }

    /// The box [lo, hi] searched, from the nominal finger.
    pub fn bounds(self, nominal: &FingerDef) -> (f64, f64) {
        let n = nominal.links.count;
        let mean = |v: &PerJoint| v.expand(n).iter().sum::<f64>() / n as f64;
        match self {
            Param::StiffnessScale => (0.3, 3.0),
            Param::StiffnessSlope => (-1.0, 1.0),
            Param::Friction => (0.0, 4.0 * mean(&nominal.joints.friction).max(0.25)),
            Param::ViscousDamping => (0.0, 0.005),
            Param::Gain => {
                let g = nominal.actuation.gain.abs().max(1e-6);
                (0.3 * g, 3.0 * g)
            }
            Param::Lag => (0.0, 0.2),
            Param::Delay => (0.0, 0.1),
            Param::NeutralAngle => (-0.1, 0.1),
            Param::TipMass => (0.0, 0.03),
        }
    }

    /// Its value in `def`, relative to `nominal` for the stiffness scale and slope.
    pub fn value(self, def: &FingerDef, nominal: &FingerDef) -> f64 {
        let n = def.links.count;
        let mean = |v: &PerJoint| v.expand(n).iter().sum::<f64>() / n as f64;
        match self {
            Param::StiffnessScale => mean(&def.joints.stiffness) / mean(&nominal.joints.stiffness),
            Param::StiffnessSlope => 0.0,
            Param::Friction => mean(&def.joints.friction),
            Param::ViscousDamping => mean(&def.joints.viscous_damping),
            Param::Gain => def.actuation.gain,
            Param::Lag => def.actuation.lag,
            Param::Delay => def.actuation.delay,
            Param::NeutralAngle => mean(&def.joints.neutral_angle),
            Param::TipMass => def.tip.mass,
        }
    }
}

/// The definition `nominal` with the parameters `params` at the values `theta`.
pub fn apply(nominal: &FingerDef, params: &[Param], theta: &[f64]) -> FingerDef {
    let mut d = nominal.clone();
    let n = d.links.count;
    let k0 = nominal.joints.stiffness.expand(n);
    let (mut scale, mut slope) = (1.0, 0.0);
    for (&p, &v) in params.iter().zip(theta) {
        match p {
            Param::StiffnessScale => scale = v,
            Param::StiffnessSlope => slope = v,
            Param::Friction => d.joints.friction = PerJoint::All(v),
            Param::ViscousDamping => d.joints.viscous_damping = PerJoint::All(v),
            Param::Gain => d.actuation.gain = v,
            Param::Lag => d.actuation.lag = v,
            Param::Delay => d.actuation.delay = v,
            Param::NeutralAngle => d.joints.neutral_angle = PerJoint::All(v),
            Param::TipMass => d.tip.mass = v,
        }
    }
    if scale != 1.0 || slope != 0.0 {
        let k: Vec<f64> = k0
            .iter()
            .enumerate()
            .map(|(i, k)| {
                let x = if n > 1 {
                    i as f64 / (n - 1) as f64
                } else {
                    0.5
                };
                k * scale * (1.0 + slope * (x - 0.5)).max(0.05)
            })
            .collect();
        d.joints.stiffness = if k.iter().all(|v| *v == k[0]) {
            PerJoint::All(k[0])
        } else {
            PerJoint::Each(k)
        };
    }
    d
}

/// Options of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOptions {
    /// The parameters fitted.
    pub params: Vec<Param>,
    /// Starts of the multi-start (the first from the nominal values).
    pub starts: usize,
    /// Levenberg–Marquardt iterations per start.
    pub max_iterations: usize,
    /// Integration settings of the replayed finger.
    pub settings: SimSettings,
}

impl Default for CalibrationOptions {
    /// [`Param::DEFAULT`], 3 starts, 30 iterations each, the default integration settings.
    fn default() -> Self {
        Self {
            params: Param::DEFAULT.to_vec(),
            starts: 3,
            max_iterations: 30,
            settings: SimSettings::default(),
        }
    }
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fitted {
    /// Which.
    pub param: Param,
    /// Its nominal value.
    pub nominal: f64,
    /// The fitted value.
    pub value: f64,
    /// Its standard deviation (`None`: the data does not determine it).
    pub std: Option<f64>,
    /// The box searched.
    pub bounds: (f64, f64),
}

/// Two parameters the data cannot separate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entangled {
    /// The first.
    pub a: Param,
    /// The second.
    pub b: Param,
    /// Their correlation.
    pub rho: f64,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The calibrated definition (the nominal one with the fitted values and the fitted
    /// measurement noise).
    pub definition: FingerDef,
    /// The fitted parameters with their uncertainty.
    pub params: Vec<Fitted>,
    /// The measurement noise σ (cm): the white part of the residual at the optimum.
    pub noise_std: f64,
    /// RMS simulation error (cm).
    pub rmse: f64,
    /// NRMSE fit per dataset, %.
    pub fit_percent: Vec<f64>,
    /// Pairs with |ρ| ≥ [`CORRELATION_WARN`].
    pub entangled: Vec<Entangled>,
    /// Finger simulations run.
    pub evaluations: usize,
    /// The start whose result was kept (0 = the nominal values).
    pub best_start: usize,
}

impl Calibration {
    /// The fit in words: "99.92 %, held out 99.92 %" (per dataset, then the held-out one).
    pub fn fit_text(&self, held_out: Option<f64>, decimals: usize) -> String {
        let fits: Vec<String> = self
            .fit_percent
            .iter()
            .map(|f| format!("{f:.decimals$} %"))
            .collect();
        format!(
            "{}{}",
            fits.join(", "),
            held_out.map_or(String::new(), |h| format!(", held out {h:.decimals$} %"))
        )
    }

    /// The warnings in words: parameters the data cannot separate, parameters at a bound.
    pub fn warnings(&self) -> Vec<String> {
        let mut w: Vec<String> = self
            .entangled
            .iter()
            .map(|e| {
                format!(
                    "{} and {} are not separable with this data (correlation {:+.3}): {}",
                    e.a.name(),
                    e.b.name(),
                    e.rho,
                    if matches!(
                        (e.a, e.b),
                        (Param::StiffnessScale, Param::Gain) | (Param::Gain, Param::StiffnessScale)
                    ) {
                        "add a static test (a slow staircase across the range)"
                    } else {
                        "fix one of them (--params) or record a richer experiment"
                    }
                )
            })
            .collect();
        for f in &self.params {
            let (lo, hi) = f.bounds;
            let tol = 1e-3 * (hi - lo);
            if (f.value - lo).abs() < tol && lo != 0.0 || (hi - f.value).abs() < tol {
                w.push(format!(
                    "{} = {} is at the bound of the box searched [{lo}, {hi}]",
                    f.param.name(),
                    f.value
                ));
            }
        }
        w
    }
}

/// The calibration experiment's input (see [`calibration_input`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationInput {
    /// u_k, actuation units, one per sample.
    pub u: Vec<f64>,
    /// The warm-up rows at the start (excluded from the cost).
    pub warmup: usize,
}

/// The calibration experiment on an actuator with the input `range` at the operating input
/// `u0` (actuation units), sampled every `ts` s: a 2.5 s warm-up at u0; a slow staircase up
/// and down across the range (six levels from 10 % to 85 % of it, 1.5 s each: the static map,
/// the gravity sag that separates the stiffness from the gain, and the friction's hysteresis);
/// back at u0 for 1.5 s; then a fast random binary sequence u0 ± 2.5 (hold 0.02 s for 6 s,
/// PRBS seed `seed`: the first mode, which separates the stiffness from the mass). Every level
/// lies inside the range.
pub fn calibration_input(
    range: (f64, f64),
    u0: f64,
    ts: f64,
    seed: u64,
) -> Result<CalibrationInput, SimError> {
    use crate::experiment::{PrbsDesign, PrbsKind};
    let (lo, hi) = range;
    let bad = |why: String| SimError::BadParameter(BadValue::new("calibration", why));
    if !(lo.is_finite() && hi.is_finite() && lo < hi && u0 >= lo && u0 <= hi && ts > 0.0) {
        return Err(bad(format!(
            "the calibration experiment needs a finite input range with u₀ inside it, found {lo}–{hi} and u₀ = {u0}"
        )));
    }
    let n = |s: f64| (s / ts).round() as usize;
    let mut u = vec![u0; n(2.5)];
    let warmup = u.len();
    let w = hi - lo;
    let up: Vec<f64> = (0..6).map(|i| lo + w * (0.1 + 0.15 * i as f64)).collect();
    for l in up.iter().chain(up.iter().rev().skip(1)) {
        u.extend(std::iter::repeat_n(*l, n(1.5)));
    }
    u.extend(std::iter::repeat_n(u0, n(1.5)));
    let half = 2.5_f64.min(0.5 * (hi - u0)).min(0.5 * (u0 - lo)).max(0.0);
    let design = PrbsDesign {
        kind: PrbsKind::Random { seed },
        low: u0 - half,
        high: u0 + half,
        hold: 0.02,
        duration: 6.0,
        warmup: 0.0,
        warmup_level: u0,
        ts,
    };
    u.extend(
        design
            .samples()
            .map_err(|e| bad(format!("the calibration PRBS: {e}")))?,
    );
    Ok(CalibrationInput { u, warmup })
}

/// The finger's noise-free simulation of `data`'s input (see the module header).
pub fn simulate_dataset(
    def: &FingerDef,
    settings: &SimSettings,
    data: &Dataset,
) -> Result<Vec<f64>, SimError> {
    let u0 = data.u.first().copied().unwrap_or(0.0);
    let mut quiet = def.clone();
    quiet.measurement.noise_std = 0.0;
    let rest = Finger::at_rest(&quiet, settings, u0)?;
    let straight = Finger::new(&quiet, settings)?;
    let y0 = data.y.first().copied().unwrap_or(0.0);
    let mut f = if (y0 - rest.delta_r()).abs() <= (y0 - straight.delta_r()).abs() {
        rest
    } else {
        straight
    };
    let mut out = Vec::with_capacity(data.len());
    let mut ch = Vec::new();
    for (k, &u) in data.u.iter().enumerate() {
        out.push(f.measure(&mut ch));
        if k + 1 < data.len() {
            f.advance(u, data.ts).map_err(|e| {
                SimError::Plant(format!(
                    "the finger diverged replaying the data at sample {k}: {e}"
                ))
            })?;
        }
    }
    Ok(out)
}

/// NRMSE fit in % of `yhat` to `y` over the rows from `from`.
pub fn fit_percent(y: &[f64], yhat: &[f64], from: usize) -> f64 {
    let y = &y[from.min(y.len())..];
    let yhat = &yhat[from.min(yhat.len())..];
    let n = y.len().min(yhat.len());
    if n == 0 {
        return 0.0;
    }
    let mean = y[..n].iter().sum::<f64>() / n as f64;
    let e: f64 = y[..n]
        .iter()
        .zip(&yhat[..n])
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    let d: f64 = y[..n]
        .iter()
        .map(|a| (a - mean) * (a - mean))
        .sum::<f64>()
        .sqrt();
    if d > 0.0 { 100.0 * (1.0 - e / d) } else { 0.0 }
}

/// The held-out fit (%) of `def` on `data` (rows after its warm-up).
pub fn held_out_fit(
    def: &FingerDef,
    settings: &SimSettings,
    data: &Dataset,
) -> Result<f64, SimError> {
    let yhat = simulate_dataset(def, settings, data)?;
    Ok(fit_percent(&data.y, &yhat, data.warmup))
}

fn logistic(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

fn logit(x: f64) -> f64 {
    let x = x.clamp(1e-6, 1.0 - 1e-6);
    (x / (1.0 - x)).ln()
}

/// The problem: data, nominal finger, parameters and their boxes.
struct Problem<'a> {
    nominal: &'a FingerDef,
    data: &'a [Dataset],
    params: &'a [Param],
    bounds: Vec<(f64, f64)>,
    settings: &'a SimSettings,
}

impl Problem<'_> {
    fn theta(&self, z: &[f64]) -> Vec<f64> {
        // Within 1e-5 of an end of the box the value is the end itself: the finger's model
        // switches paths at zero (no lag, no damping, no dead time), so "almost zero" must be
        // zero exactly for the nominal finger to be reproduced exactly.
        z.iter()
            .zip(&self.bounds)
            .map(|(z, (lo, hi))| {
                let s = logistic(*z);
                let s = if s < 1e-5 {
                    0.0
                } else if s > 1.0 - 1e-5 {
                    1.0
                } else {
                    s
                };
                lo + (hi - lo) * s
            })
            .collect()
    }

    fn z(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .zip(&self.bounds)
            .map(|(t, (lo, hi))| logit((t - lo) / (hi - lo)))
            .collect()
    }

    /// Residuals y − ŷ over the rows after each warm-up, stacked (an unstable replay gives a
    /// large constant residual, so the search backs off).
    fn residuals(&self, theta: &[f64]) -> Vec<f64> {
        let def = apply(self.nominal, self.params, theta);
        let mut r = Vec::new();
        for d in self.data {
            match simulate_dataset(&def, self.settings, d) {
                Ok(yhat) => r.extend(d.y.iter().zip(&yhat).skip(d.warmup).map(|(y, yh)| y - yh)),
                Err(_) => r.extend(std::iter::repeat_n(10.0, d.len().saturating_sub(d.warmup))),
            }
        }
        r
    }

    /// Forward-difference steps in θ.
    fn steps(&self) -> Vec<f64> {
        self.params
            .iter()
            .zip(&self.bounds)
            .map(|(p, (lo, hi))| match p {
                Param::Delay => 2.0 * self.settings.max_step.max(1e-4),
                _ => 1e-3 * (hi - lo),
            })
            .collect()
    }

    /// The Jacobian ∂r/∂θ at `theta` (columns in parallel; a step that would leave the box
    /// goes the other way).
    fn jacobian_theta(&self, theta: &[f64], r0: &[f64]) -> Vec<Vec<f64>> {
        let steps = self.steps();
        (0..theta.len())
            .into_par_iter()
            .map(|j| {
                let hi = self.bounds[j].1;
                let mut h = steps[j];
                if theta[j] + h > hi {
                    h = -h;
                }
                let mut t = theta.to_vec();
                t[j] += h;
                let r = self.residuals(&t);
                r.iter().zip(r0).map(|(a, b)| (a - b) / h).collect()
            })
            .collect()
    }
}

fn cost(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|x| x * x).sum::<f64>()
}

/// Levenberg–Marquardt on z from `z0`; returns (z, cost, evaluations).
fn lm(problem: &Problem<'_>, z0: Vec<f64>, max_iter: usize) -> (Vec<f64>, f64, usize) {
    use nalgebra::{DMatrix, DVector};
    let p = z0.len();
    let mut z = z0;
    let mut theta = problem.theta(&z);
    let mut r = problem.residuals(&theta);
    let mut v = cost(&r);
    let mut evals = 1;
    let mut lambda = 1e-2;
    for _ in 0..max_iter {
        // Chain rule: ∂r/∂z = ∂r/∂θ · dθ/dz.
        let jt = problem.jacobian_theta(&theta, &r);
        evals += p;
        let dz: Vec<f64> = z
            .iter()
            .zip(&problem.bounds)
            .map(|(z, (lo, hi))| {
                let s = logistic(*z);
                (hi - lo) * s * (1.0 - s)
            })
            .collect();
        let m = r.len();
        let mut j = DMatrix::zeros(m, p);
        for (c, col) in jt.iter().enumerate() {
            for (i, x) in col.iter().enumerate() {
                j[(i, c)] = x * dz[c];
            }
        }
        let jtj = j.transpose() * &j;
        let g = j.transpose() * DVector::from_column_slice(&r);
        let mut accepted = false;
        for _ in 0..8 {
            let mut a = jtj.clone();
            for d in 0..p {
                a[(d, d)] += lambda * jtj[(d, d)].max(1e-12);
            }
            let Some(step) = a.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let zn: Vec<f64> = z.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            let tn = problem.theta(&zn);
            let rn = problem.residuals(&tn);
            evals += 1;
            let vn = cost(&rn);
            if vn < v {
                let rel = (v - vn) / v.max(1e-300);
                let small = step.norm() < 1e-7;
                z = zn;
                theta = tn;
                r = rn;
                v = vn;
                lambda = (lambda / 3.0).max(1e-9);
                accepted = true;
                if rel < 1e-6 || small {
                    return (z, v, evals);
                }
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    (z, v, evals)
}

/// A fixed low-discrepancy point in [0, 1]^p (the Halton sequence, bases 2, 3, 5, …).
fn halton(index: usize, p: usize) -> Vec<f64> {
    const PRIMES: [usize; 10] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29];
    (0..p)
        .map(|d| {
            let b = PRIMES[d % PRIMES.len()];
            let (mut f, mut r, mut i) = (1.0, 0.0, index);
            while i > 0 {
                f /= b as f64;
                r += f * (i % b) as f64;
                i /= b;
            }
            r
        })
        .collect()
}

/// The measurement noise from the data's plateaus: over the last 0.5 s of every run of at
/// least 1 s at a constant input after the warm-up (the staircase's levels, where the
/// friction holds the finger still), the spread of y about its mean; the median over the
/// plateaus (one still ringing does not count); `None` without such a run.
fn plateau_noise(data: &[Dataset]) -> Option<f64> {
    let mut spreads = Vec::new();
    for d in data {
        let need = (1.0 / d.ts).round() as usize;
        let tail = (0.5 / d.ts).round() as usize;
        let mut start = d.warmup.min(d.len());
        for k in start + 1..=d.len() {
            if k == d.len() || d.u[k] != d.u[start] {
                if k - start >= need && tail >= 2 {
                    let y = &d.y[k - tail..k];
                    let mean = y.iter().sum::<f64>() / tail as f64;
                    let ss = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
                    spreads.push((ss / (tail - 1) as f64).sqrt());
                }
                start = k;
            }
        }
    }
    if spreads.is_empty() {
        return None;
    }
    spreads.sort_by(f64::total_cmp);
    Some(spreads[spreads.len() / 2])
}

/// One search: the parameters fitted and their boxes.
type Branch = (Vec<Param>, Vec<(f64, f64)>);

/// The multi-start search on `problem`: (z, cost, evaluations, the start kept).
fn search(
    problem: &Problem<'_>,
    nominal: &FingerDef,
    opts: &CalibrationOptions,
) -> (Vec<f64>, f64, usize, usize) {
    let p = problem.params.len();
    let theta_nominal: Vec<f64> = problem
        .params
        .iter()
        .zip(&problem.bounds)
        .map(|(q, (lo, hi))| q.value(nominal, nominal).clamp(*lo, *hi))
        .collect();
    let mut starts = vec![problem.z(&theta_nominal)];
    for s in 1..opts.starts.max(1) {
        // Spread around the nominal: halfway between it and a Halton point of the box.
        let h = halton(s, p);
        let t: Vec<f64> = theta_nominal
            .iter()
            .zip(&problem.bounds)
            .zip(&h)
            .map(|((t, (lo, hi)), u)| 0.5 * t + 0.5 * (lo + (hi - lo) * u))
            .collect();
        starts.push(problem.z(&t));
    }
    let mut evaluations = 0;
    let mut best = (Vec::new(), f64::INFINITY, 0);
    for (i, z0) in starts.into_iter().enumerate() {
        let (z, v, e) = lm(problem, z0, opts.max_iterations);
        evaluations += e;
        if v < best.1 {
            best = (z, v, i);
        }
    }
    (best.0, best.1, evaluations, best.2)
}

/// Calibrate `nominal` to `data` (see the module header).
pub fn calibrate(
    nominal: &FingerDef,
    data: &[Dataset],
    opts: &CalibrationOptions,
) -> Result<Calibration, SimError> {
    let bad = |why: String| SimError::BadParameter(BadValue::new("calibration", why));
    if data.is_empty() {
        return Err(bad("no data to calibrate on".into()));
    }
    if opts.params.is_empty() {
        return Err(bad("no parameter to fit".into()));
    }
    for d in data {
        d.validate()
            .map_err(|e| bad(format!("the data is not usable: {e}")))?;
    }
    let rows: usize = data.iter().map(|d| d.len().saturating_sub(d.warmup)).sum();
    let p = opts.params.len();
    if rows <= 5 * p {
        return Err(bad(format!(
            "{rows} rows after the warm-up are too few to fit {p} parameters (at least {})",
            5 * p + 1
        )));
    }
    // The tip mass: PyBullet's merged-link inertia (the model softpid's finger reproduces)
    // jumps as soon as a tip exists, so the search runs twice, without a tip (the nominal
    // one kept) and with one of at least 0.5 g, and keeps the better.
    let branches: Vec<Branch> = if opts.params.contains(&Param::TipMass) {
        let without: Vec<Param> = opts
            .params
            .iter()
            .copied()
            .filter(|q| *q != Param::TipMass)
            .collect();
        let with = opts.params.clone();
        let bw: Vec<(f64, f64)> = with
            .iter()
            .map(|q| match q {
                Param::TipMass => (0.0005, q.bounds(nominal).1),
                _ => q.bounds(nominal),
            })
            .collect();
        let bo: Vec<(f64, f64)> = without.iter().map(|q| q.bounds(nominal)).collect();
        let mut v = Vec::new();
        if !without.is_empty() {
            v.push((without, bo));
        }
        v.push((with, bw));
        v
    } else {
        let b = opts.params.iter().map(|q| q.bounds(nominal)).collect();
        vec![(opts.params.clone(), b)]
    };
    let problems: Vec<Problem<'_>> = branches
        .iter()
        .map(|(params, bounds)| Problem {
            nominal,
            data,
            params,
            bounds: bounds.clone(),
            settings: &opts.settings,
        })
        .collect();
    // (the branch, θ, cost, the start kept)
    let mut best: Option<(usize, Vec<f64>, f64, usize)> = None;
    let mut evaluations = 0;
    for (i, problem) in problems.iter().enumerate() {
        let (z, v, evals, start) = search(problem, nominal, opts);
        evaluations += evals;
        if best.as_ref().is_none_or(|b| v < b.2) {
            best = Some((i, problem.theta(&z), v, start));
        }
    }
    let (branch, theta, v, best_start) = best.ok_or_else(|| bad("no start ran".into()))?;
    let problem = &problems[branch];
    let (params, bounds) = (problem.params, &problem.bounds);
    let p = params.len();
    let r = problem.residuals(&theta);
    let n = r.len();
    let sigma2 = 2.0 * v / (n.saturating_sub(p).max(1)) as f64;
    let jt = problem.jacobian_theta(&theta, &r);
    let mut jtj = nalgebra::DMatrix::zeros(p, p);
    for a in 0..p {
        for b in 0..p {
            jtj[(a, b)] = jt[a].iter().zip(&jt[b]).map(|(x, y)| x * y).sum::<f64>();
        }
    }
    let cov = jtj.clone().try_inverse().map(|m| m * sigma2);
    let std: Vec<Option<f64>> = (0..p)
        .map(|i| {
            cov.as_ref()
                .map(|c| c[(i, i)])
                .filter(|x| x.is_finite() && *x >= 0.0)
                .map(f64::sqrt)
        })
        .collect();
    let mut entangled = Vec::new();
    if let Some(c) = &cov {
        for a in 0..p {
            for b in a + 1..p {
                let d = (c[(a, a)] * c[(b, b)]).sqrt();
                if d > 0.0 {
                    let rho = c[(a, b)] / d;
                    if rho.abs() >= CORRELATION_WARN {
                        entangled.push(Entangled {
                            a: params[a],
                            b: params[b],
                            rho,
                        });
                    }
                }
            }
        }
    }
    let mut definition = apply(nominal, params, &theta);
    // The measurement noise: the white part of the residual. White noise of σ gives first
    // differences of variance 2σ², a smooth model error almost none, so σ = rms(Δe)/√2 (over
    // each dataset's rows, not across the joins).
    let noise_std = plateau_noise(data).unwrap_or_else(|| {
        let (mut sum, mut count, mut at) = (0.0, 0usize, 0usize);
        for d in data {
            let m = d.len().saturating_sub(d.warmup);
            let e = &r[at..(at + m).min(r.len())];
            for w in e.windows(2) {
                sum += (w[1] - w[0]).powi(2);
                count += 1;
            }
            at += m;
        }
        if count > 0 {
            (sum / count as f64 / 2.0).sqrt()
        } else {
            sigma2.sqrt()
        }
    });
    definition.measurement.noise_std = noise_std;
    let mut fit = Vec::with_capacity(data.len());
    let quiet = apply(nominal, params, &theta);
    for d in data {
        fit.push(held_out_fit(&quiet, &opts.settings, d)?);
    }
    let fitted: Vec<Fitted> = params
        .iter()
        .zip(&theta)
        .zip(&std)
        .zip(bounds)
        .map(|(((q, t), s), b)| Fitted {
            param: *q,
            nominal: q.value(nominal, nominal),
            value: *t,
            std: *s,
            bounds: *b,
        })
        .collect();
    let mut fitted = fitted;
    if opts.params.contains(&Param::TipMass) && !params.contains(&Param::TipMass) {
        // No tip fitted better than any tip of 0.5 g or more: the nominal tip stays.
        fitted.push(Fitted {
            param: Param::TipMass,
            nominal: nominal.tip.mass,
            value: nominal.tip.mass,
            std: None,
            bounds: Param::TipMass.bounds(nominal),
        });
    }
    Ok(Calibration {
        definition,
        params: fitted,
        noise_std,
        rmse: (2.0 * v / n.max(1) as f64).sqrt(),
        fit_percent: fit,
        entangled,
        evaluations,
        best_start,
    })
}
