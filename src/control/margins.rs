//! Exact stability margins of a loop L(z) = N/D (unity negative feedback), from the real
//! roots in x = cos θ ∈ [−1, 1] of the crossover polynomials (see [`super::unitcircle`]) —
//! no frequency grid, so no spurious ω = 0 margins and no missed crossovers (the two
//! failures of python-control's `margin()` on these loops, tests/data/reference/README.md).
//!
//! * Phase crossovers: L(e^{jθ}) real and negative, Im(D·conj N) = 0 — the same condition
//!   as the unit-circle crossings of D + K·N ([`super::ultimate::crossings`]) with
//!   K = −1/L. The gain margin `gm` is the smallest such K > 1 (how much the loop gain can
//!   grow before a pole reaches the circle; `None` = infinite), `gm_lower` the largest K < 1
//!   (conditionally stable loops: how much it can shrink). `gm_db` = 20·log₁₀ gm.
//! * Gain crossovers: |L| = 1, |N|² − |D|² = 0 (a cosine polynomial in x). Phase margin at
//!   each: pm = 180° + ∠L ∈ (−180°, 180°]; `pm` is the smallest (`None` if |L| never
//!   equals 1, i.e. infinite phase margin).
//! * Maximum sensitivity Ms = max_θ |1/(1 + L)| = max √(|D|²/|D + N|²): the stationary points
//!   of the ratio of two cosine polynomials are the real roots of A′B − AB′, plus θ = 0, π;
//!   `None` when a closed-loop pole is on the circle (Ms = ∞). Lightly damped closed-loop
//!   poles make that polynomial ill-conditioned near x = 1, so its roots, the closed-loop
//!   pole angles and the maxima of a 256-point grid only seed a climb on the exact
//!   derivative of ln|S| evaluated in z ([`max_sensitivity`]).
//!
//! Frequencies are in rad/s (ω = θ/ts), margins as factors, phases in degrees.

use serde::{Deserialize, Serialize};

use super::ControlError;
use super::tf::Tf;
use super::ultimate::{Crossing, crossings};
use super::unitcircle::{polish_mag_root, re_poly, real_roots_in_unit_interval, unit};
use crate::poly::Poly;

/// Gain and phase margins, crossover frequencies and the maximum sensitivity of a loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// Upper gain margin (factor, > 1 for a stable loop); `None` = infinite.
    pub gm: Option<f64>,
    /// 20·log₁₀(gm) in dB.
    pub gm_db: Option<f64>,
    /// Phase-crossover frequency of `gm` (rad/s).
    pub wpc: Option<f64>,
    /// Lower gain margin (factor < 1) of a conditionally stable loop.
    pub gm_lower: Option<f64>,
    /// Phase margin (degrees), the smallest over the gain crossovers; `None` = infinite.
    pub pm: Option<f64>,
    /// Gain-crossover frequency of `pm` (rad/s).
    pub wgc: Option<f64>,
    /// Maximum sensitivity; `None` = infinite (closed-loop pole on the circle).
    pub ms: Option<f64>,
    /// Frequency of the maximum sensitivity (rad/s).
    pub wms: Option<f64>,
    /// Every phase crossover as (K = −1/L, θ, ω).
    pub phase_crossovers: Vec<Crossing>,
    /// Every gain crossover as (ω rad/s, phase margin there in degrees).
    pub gain_crossovers: Vec<(f64, f64)>,
}

/// The margins of L (see the module header).
pub fn margins(l: &Tf) -> Result<Margins, ControlError> {
    let ts = l.ts();
    let (n, d) = (l.num(), l.den());
    let pcs = crossings(d, n, ts)?;
    let upper = pcs
        .iter()
        .filter(|c| c.k >= 1.0)
        .min_by(|a, b| a.k.total_cmp(&b.k));
    let lower = pcs
        .iter()
        .filter(|c| c.k < 1.0)
        .max_by(|a, b| a.k.total_cmp(&b.k));

    // Gain crossovers.
    let g = &re_poly(n, n) - &re_poly(d, d);
    let mut gcs: Vec<(f64, f64)> = Vec::new();
    for th in real_roots_in_unit_interval(&g, 1e-3)? {
        let th = polish_mag_root(n, d, th);
        let lz = l.eval(unit(th));
        if !(lz.norm() - 1.0).abs().lt(&1e-6) {
            continue;
        }
        let mut pm = 180.0 + lz.arg().to_degrees();
        if pm > 180.0 {
            pm -= 360.0;
        }
        if !gcs.iter().any(|(w, _)| (w - th / ts).abs() < 1e-9 / ts) {
            gcs.push((th / ts, pm));
        }
    }
    let best_pm = gcs.iter().min_by(|a, b| a.1.total_cmp(&b.1)).copied();

    let (ms, wms) = match max_sensitivity(n, d)? {
        Some((m, th)) => (Some(m), Some(th / ts)),
        None => (None, None),
    };
    Ok(Margins {
        gm: upper.map(|c| c.k),
        gm_db: upper.map(|c| 20.0 * c.k.log10()),
        wpc: upper.map(|c| c.w),
        gm_lower: lower.map(|c| c.k),
        pm: best_pm.map(|p| p.1),
        wgc: best_pm.map(|p| p.0),
        ms,
        wms,
        phase_crossovers: pcs,
        gain_crossovers: gcs,
    })
}

/// |S(e^{jθ})| = |D|/|D + N|.
fn sens(n: &Poly, d: &Poly, th: f64) -> f64 {
    let z = unit(th);
    let dv = d.eval_complex(z);
    let cv = dv + n.eval_complex(z);
    dv.norm() / cv.norm()
}

/// h(θ) = ½·d/dθ ln|S|² = Im(z·C′/C) − Im(z·D′/D), C = D + N, evaluated pointwise in z
/// (accurate even where |D| and |C| are tiny, unlike the monomial coefficients in x).
fn dlog_sens(c: &Poly, d: &Poly, th: f64) -> f64 {
    let z = unit(th);
    let (cv, dc) = c.eval_with_derivative(z);
    let (dv, dd) = d.eval_with_derivative(z);
    if dv.norm() == 0.0 {
        return f64::INFINITY;
    }
    (z * dc / cv).im - (z * dd / dv).im
}

/// Climb to the local maximum of |S| nearest to θ0: bracket a +/− sign change of h by
/// doubling steps, then bisect. Returns the angle (clamped to [0, π]).
fn climb(c: &Poly, d: &Poly, th0: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let h0 = dlog_sens(c, d, th0);
    if h0 == 0.0 || h0.is_nan() {
        return th0;
    }
    let dir = if h0 > 0.0 { 1.0 } else { -1.0 };
    let mut step = 1e-6;
    let mut b = th0;
    let mut a;
    loop {
        let t = (b + dir * step).clamp(0.0, pi);
        let h = dlog_sens(c, d, t);
        if (h > 0.0) != (dir > 0.0) {
            a = b;
            b = t;
            break;
        }
        if t == 0.0 || t == pi {
            return t;
        }
        b = t;
        step *= 2.0;
        if step > 1.0 {
            return b;
        }
    }
    // h(a) has the sign of dir, h(b) the other: bisect.
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if (dlog_sens(c, d, m) > 0.0) == (dir > 0.0) {
            a = m;
        } else {
            b = m;
        }
        if (b - a).abs() < 1e-15 {
            break;
        }
    }
    0.5 * (a + b)
}

/// (Ms, θ at the maximum), `None` when D + N vanishes on the circle.
///
/// Candidates: the stationary points from the real roots of A′B − AB′ (x = cos θ, accepted
/// loosely, since near-circle closed-loop poles make that polynomial ill-conditioned), the
/// angles of the closed-loop poles, θ = 0, π and the local maxima of a 256-point grid;
/// each is then climbed to its local maximum on the exact derivative of ln|S| (evaluated
/// in z), so the result is a true local maximum wherever the candidates came from.
pub fn max_sensitivity(n: &Poly, d: &Poly) -> Result<Option<(f64, f64)>, ControlError> {
    let pi = std::f64::consts::PI;
    let c = d + n;
    let a = re_poly(d, d);
    let b = re_poly(&c, &c);
    // Closed-loop pole on the circle ⇔ |D + N| = 0 somewhere on it.
    let cn: f64 = c.coeffs().iter().map(|x| x.abs()).sum();
    let poles = c.roots()?;
    for p in &poles {
        if (p.norm() - 1.0).abs() < 1e-12
            && c.eval_complex(unit(p.arg().abs())).norm() <= 1e-12 * cn
        {
            return Ok(None);
        }
    }
    let stat = &(&a.derivative() * &b) - &(&a * &b.derivative());
    let mut cands = vec![0.0, pi];
    cands.extend(real_roots_in_unit_interval(&stat, 0.1)?);
    cands.extend(poles.iter().map(|p| p.arg().abs()));
    let m = 256;
    let grid: Vec<f64> = (0..=m)
        .map(|i| sens(n, d, pi * i as f64 / m as f64))
        .collect();
    for i in 1..m {
        if grid[i] >= grid[i - 1] && grid[i] >= grid[i + 1] {
            cands.push(pi * i as f64 / m as f64);
        }
    }
    let mut best = (f64::NEG_INFINITY, 0.0);
    for th in cands {
        for t in [th, climb(&c, d, th)] {
            let s = sens(n, d, t);
            if s > best.0 {
                best = (s, t);
            }
        }
    }
    if !best.0.is_finite() {
        return Ok(None);
    }
    Ok(Some(best))
}
