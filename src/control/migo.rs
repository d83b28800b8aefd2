//! Robust type-1 PI/PID design: M-constrained integral gain optimisation (MIGO, Åström &
//! Hägglund, *Advanced PID Control*, 2006, §6.7): the largest integral gain ki (1/s) — the
//! best low-frequency disturbance rejection, IE = 1/ki for a unit load step — such that on
//! **every** model of a set the closed loop is stable and the maximum sensitivity
//! Ms = max_ω |1/(1 + C·G)(e^{jωTs})| ≤ Ms_max (Ms ≤ 1.6 guarantees GM ≥ Ms/(Ms − 1) = 2.67
//! and PM ≥ 2·asin(1/(2Ms)) = 36.4°).
//!
//! Search (deterministic): the structure (ts, discretisations) comes from a template;
//! kp_max is the largest feasible kp with a vanishing ki (10⁻⁶, bisection), kd_max the
//! largest feasible kd with kp = 0 and that ki; kp runs over 9 points of [0, kp_max] and,
//! for a PID, kd over 6 points of [0, kd_max); at each the largest feasible ki is found by
//! bracketing from the previous grid point's value (×2 / ÷2 steps) then bisection to a
//! relative 10⁻⁴; the best grid point is refined by golden-section search in kp (12 steps)
//! between its grid neighbours. Feasibility is [`robust_check`](super::robust::robust_check)
//! on the set.

use super::ControlError;
use super::pid::{Pid, PidConfig};
use super::robust::robust_check;
use super::tf::Tf;
use super::tuning::Gains;

/// The default Ms bound of the robust designs.
pub const MS_MAX: f64 = 1.6;

/// Feasible: every loop stable and its Ms ≤ `ms_max`.
fn feasible(template: &PidConfig, g: Gains, plants: &[Tf], ms_max: f64) -> bool {
    let cfg = PidConfig {
        kp: g.kp,
        ki: g.ki,
        kd: g.kd,
        ..template.clone()
    };
    let Ok(pid) = Pid::new(cfg) else {
        return false;
    };
    match robust_check(&pid, plants) {
        Ok(r) => r.worst_ms.is_some_and(|m| m <= ms_max),
        Err(_) => false,
    }
}

/// Largest t in [0, ∞) with `ok(t)` (assumed monotone), `ok(0)` true, to a relative `tol`:
/// a bracket from `start` (doubling up while feasible, halving down while not), then
/// bisection; capped at 1e9.
fn largest(ok: &dyn Fn(f64) -> bool, start: f64, tol: f64) -> f64 {
    let (mut lo, mut hi);
    if ok(start) {
        lo = start;
        hi = 2.0 * start;
        while ok(hi) {
            lo = hi;
            hi *= 2.0;
            if hi > 1e9 {
                return lo;
            }
        }
    } else {
        hi = start;
        lo = 0.5 * start;
        while !ok(lo) {
            hi = lo;
            lo *= 0.5;
            if lo < 1e-12 {
                return 0.0;
            }
        }
    }
    for _ in 0..60 {
        if hi - lo <= tol * hi {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The MIGO gains of the module header: PI when `derivative` is false (kd = 0), else PID.
/// Fails when no stabilising controller of the template's structure meets the bound (not
/// even a tiny integral gain).
pub fn migo(
    template: &PidConfig,
    plants: &[Tf],
    ms_max: f64,
    derivative: bool,
) -> Result<Gains, ControlError> {
    if plants.is_empty() || !(ms_max.is_finite() && ms_max > 1.0) {
        return Err(ControlError::InvalidParameter {
            name: "ms_max",
            value: ms_max,
            why: "the robust design needs at least one model and an Ms bound above 1",
        });
    }
    let ok = |g: Gains| feasible(template, g, plants, ms_max);
    let g = |kp, ki, kd| Gains { kp, ki, kd };
    // A tiny integral action must be feasible, or no type-1 design meets the bound.
    let ki_probe = 1e-6;
    if !ok(g(0.0, ki_probe, 0.0)) {
        return Err(ControlError::InvalidParameter {
            name: "ms_max",
            value: ms_max,
            why: "no integral controller meets the Ms bound on every model",
        });
    }
    let hint = std::cell::Cell::new(1.0_f64);
    let ki_of = |kp: f64, kd: f64| -> f64 {
        if !ok(g(kp, ki_probe, kd)) {
            return 0.0;
        }
        let ki = largest(&|ki| ki <= ki_probe || ok(g(kp, ki, kd)), hint.get(), 1e-4);
        if ki > ki_probe {
            hint.set(ki);
        }
        ki
    };
    let kp_max = largest(&|kp| kp == 0.0 || ok(g(kp, ki_probe, 0.0)), 0.1, 1e-4);
    let kd_max = if derivative {
        largest(&|kd| kd == 0.0 || ok(g(0.0, ki_probe, kd)), 1e-3, 1e-4)
    } else {
        0.0
    };
    let n_kp = 9;
    let n_kd = if derivative { 6 } else { 1 };
    let mut best = (0.0, 0.0, ki_of(0.0, 0.0), 0usize);
    for j in 0..n_kd {
        let kd = kd_max * j as f64 / n_kd.max(2) as f64;
        for i in 0..n_kp {
            let kp = kp_max * i as f64 / (n_kp - 1) as f64;
            let ki = ki_of(kp, kd);
            if ki > best.2 {
                best = (kp, kd, ki, i);
            }
        }
    }
    // Golden-section refinement in kp between the grid neighbours.
    let (mut kp_best, kd, mut ki_best, i) = best;
    let step = kp_max / (n_kp - 1) as f64;
    let (mut a, mut b) = (
        (i as f64 - 1.0).max(0.0) * step,
        ((i + 1) as f64 * step).min(kp_max),
    );
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - phi * (b - a);
    let mut d = a + phi * (b - a);
    let (mut fc, mut fd) = (ki_of(c, kd), ki_of(d, kd));
    for _ in 0..12 {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = ki_of(c, kd);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = ki_of(d, kd);
        }
    }
    for (kp, ki) in [(c, fc), (d, fd)] {
        if ki > ki_best {
            kp_best = kp;
            ki_best = ki;
        }
    }
    Ok(g(kp_best, ki_best, kd))
}
