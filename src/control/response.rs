//! Time responses on the model: the closed loop as a transfer function, the closed loop
//! simulated sample by sample with the [`Pid`] difference equation, the thesis ramp, and
//! step/tracking metrics.
//!
//! Timing (docs/architecture.md §3): at sample k the plant output y_k depends only on u_{k−1}, u_{k−2},
//! … (models of the finger have nk ≥ 1), the controller computes u_k from r_k and y_k, and
//! u_k is held until t_{k+1}. [`simulate_loop`] does exactly that with the plant's
//! difference equation, so it equals the response of T = C·G/(1 + C·G) from rest whenever
//! no limit, anti-windup or dead-band is active (tests prove it). Units: t in s, y in the
//! model's output units (cm for the finger), u in actuation units.

use serde::{Deserialize, Serialize};

use super::ControlError;
use super::pid::Pid;
use super::tf::Tf;

/// The thesis ramp (docs/architecture.md §3): triangle from 0 with slope ±`slope` (units/s),
/// direction flipping every `half_period` s, samples t = 0, ts, …, `duration` (inclusive).
pub fn triangle_ramp(duration: f64, ts: f64, slope: f64, half_period: f64) -> Vec<f64> {
    let n = (duration / ts).round() as usize + 1;
    (0..n)
        .map(|k| {
            let t = k as f64 * ts;
            let ph = t.rem_euclid(2.0 * half_period);
            if ph < half_period {
                slope * ph
            } else {
                slope * (2.0 * half_period - ph)
            }
        })
        .collect()
}

/// The default thesis ramp: 30 s, slope 0.1 cm/s, flips every 5 s (3001 samples at 10 ms).
pub fn thesis_ramp(ts: f64) -> Vec<f64> {
    triangle_ramp(30.0, ts, 0.1, 5.0)
}

/// Closed-loop output y for reference r through T = L/(1 + L), from rest.
pub fn closed_loop_response(l: &Tf, r: &[f64]) -> Result<Vec<f64>, ControlError> {
    l.unity_feedback()?.simulate(r)
}

/// Signals of a simulated loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopRun {
    /// Plant output y_k.
    pub y: Vec<f64>,
    /// Controller output u_k (held during [t_k, t_{k+1})).
    pub u: Vec<f64>,
    /// Error e_k = r_k − y_k.
    pub e: Vec<f64>,
}

/// Run the PID difference equation against the plant's difference equation, from the
/// controller's current state and the plant at rest. Errors for a plant with direct
/// feedthrough (an algebraic loop) or an improper plant.
pub fn simulate_loop(pid: &mut Pid, plant: &Tf, r: &[f64]) -> Result<LoopRun, ControlError> {
    if plant.relative_degree() < 1 {
        if plant.is_proper() {
            return Err(ControlError::AlgebraicLoop);
        }
        return Err(ControlError::Improper {
            what: "plant",
            num: plant.num().degree(),
            den: plant.den().degree(),
        });
    }
    let (b, a) = plant.difference_equation()?;
    let n = a.len();
    let mut run = LoopRun {
        y: Vec::with_capacity(r.len()),
        u: Vec::with_capacity(r.len()),
        e: Vec::with_capacity(r.len()),
    };
    for (k, rk) in r.iter().enumerate() {
        let mut y = 0.0;
        for j in 1..n.min(k + 1) {
            y += b[j] * run.u[k - j] - a[j] * run.y[k - j];
        }
        let u = pid.step(*rk, y);
        run.y.push(y);
        run.u.push(u);
        run.e.push(rk - y);
    }
    Ok(run)
}

/// Step-response metrics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Last sample of the response.
    pub final_value: f64,
    /// Peak overshoot in % of the reference step (0 if none).
    pub overshoot_pct: f64,
    /// Peak value.
    pub peak: f64,
    /// Time of the peak (s).
    pub peak_time: f64,
    /// 10 → 90 % rise time (s), `None` if not reached.
    pub rise_time: Option<f64>,
    /// Time after which |y − r| stays within 2 % of r (s), `None` if never.
    pub settling_time: Option<f64>,
}

/// Metrics of a response `y` to a step of height `r` (≠ 0), sampled every `ts` s.
pub fn step_metrics(y: &[f64], r: f64, ts: f64) -> StepMetrics {
    let (mut peak, mut ipk) = (f64::NEG_INFINITY, 0);
    for (i, v) in y.iter().enumerate() {
        if v * r.signum() > peak {
            peak = v * r.signum();
            ipk = i;
        }
    }
    let peak = peak * r.signum();
    let overshoot_pct = ((peak - r) / r * 100.0).max(0.0);
    let first = |lvl: f64| y.iter().position(|v| v / r >= lvl);
    let rise_time = match (first(0.1), first(0.9)) {
        (Some(a), Some(b)) => Some((b as f64 - a as f64) * ts),
        _ => None,
    };
    let band = 0.02 * r.abs();
    let settling_time = match y.iter().rposition(|v| (v - r).abs() > band) {
        None => Some(0.0),
        Some(i) if i + 1 < y.len() => Some((i + 1) as f64 * ts),
        Some(_) => None,
    };
    StepMetrics {
        final_value: y.last().copied().unwrap_or(0.0),
        overshoot_pct,
        peak,
        peak_time: ipk as f64 * ts,
        rise_time,
        settling_time,
    }
}

/// Tracking metrics of y against r.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackingMetrics {
    /// √(mean (r − y)²).
    pub rmse: f64,
    /// max |r − y|.
    pub max_abs_error: f64,
    /// r − y at the last sample.
    pub final_error: f64,
}

/// RMSE, max and final error of y against r (equal lengths).
pub fn tracking_metrics(r: &[f64], y: &[f64]) -> TrackingMetrics {
    let n = r.len().min(y.len()).max(1);
    let mut s = 0.0;
    let mut m: f64 = 0.0;
    for (a, b) in r.iter().zip(y) {
        let e = a - b;
        s += e * e;
        m = m.max(e.abs());
    }
    TrackingMetrics {
        rmse: (s / n as f64).sqrt(),
        max_abs_error: m,
        final_error: match (r.last(), y.last()) {
            (Some(a), Some(b)) => a - b,
            _ => 0.0,
        },
    }
}
