//! Model validation: poles and zeros (with first-order confidence), near pole–zero
//! cancellations, stability, frequency response, residual whiteness and input–residual
//! independence, and the criteria on fresh data.
//!
//! * Poles are the z-roots of A, zeros those of B (the nk delay adds nk poles at 0, not
//!   listed), noise zeros those of C. Stable: every pole strictly inside the unit circle.
//! * Root confidence: for a simple root r of P(z) = Σ pᵢ zⁿ⁻ⁱ, ∂r/∂pᵢ = −rⁿ⁻ⁱ/P′(r), so
//!   E|δr|² ≈ gᴴ Σ g with Σ the coefficient covariance; `std` = √(E|δr|²) (None without a
//!   covariance or at a multiple root).
//! * Near cancellation: a pole and a zero of B (or of C) closer than
//!   [`CANCELLATION_DISTANCE`] = 0.05 in the z-plane — the sign of an over-fitted order.
//! * Frequency response G(e^{jωts}) = e^{−jωts·nk} B(e^{−jωts})/A(e^{−jωts}) on a log grid of
//!   ω from 10⁻³·ω_N to the Nyquist frequency ω_N = π/ts (rad/s); magnitude in dB, phase in
//!   degrees, unwrapped.
//! * Residual ACF ρ(k) = Σ ε(t)ε(t−k)/Σ ε², k = 0…M, and input–residual CCF
//!   ρ_εu(τ) = Σ ε(t)ũ(t−τ)/√(Σε² Σũ²), τ = −M…M (ũ = u − ū), both with the 99 % bound
//!   2.576/√N for white residuals (MATLAB `resid`).
//! * Whiteness: Ljung–Box Q = N(N+2) Σ_{k=1..m} ρ(k)²/(N−k), m = min(20, N/4) lags, passes
//!   when Q is below the 99 % quantile of χ²(m) (Wilson–Hilferty approximation).

use std::ops::Range;

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use super::IdentError;
use super::criteria::{self, Scores};
use super::data;
use super::model::Model;
use crate::experiment::Dataset;
use crate::poly::Poly;
use crate::poly::roots::{is_schur_stable, roots_by_modulus};

type C64 = Complex<f64>;

/// True when every z-root of the q⁻¹ polynomial `p` = [p₀, p₁, …] (p₀ ≠ 0) lies strictly inside
/// the unit circle (Schur–Cohn, no roots computed): a stable A, a minimum-phase C.
pub(crate) fn q_inv_stable(p: &[f64]) -> bool {
    is_schur_stable(&Poly::from_descending(p))
}

/// Distance in the z-plane below which a pole and a zero count as a near cancellation.
pub const CANCELLATION_DISTANCE: f64 = 0.05;

/// Two-sided 99 % standard normal quantile.
pub const Z99: f64 = 2.575_829_303_549;

/// Lags of the residual correlation functions in a [`Report`].
pub const CORRELATION_LAGS: usize = 25;

/// One root in the z-plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Root {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
    /// Modulus |z|.
    pub abs: f64,
    /// First-order standard deviation of the root position √E|δr|², when known.
    pub std: Option<f64>,
}

/// Poles and zeros of a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoleZero {
    /// Roots of A.
    pub poles: Vec<Root>,
    /// Roots of B.
    pub zeros: Vec<Root>,
    /// Roots of C.
    pub noise_zeros: Vec<Root>,
}

/// Which polynomial the cancelling zero belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ZeroKind {
    /// A zero of B (input path).
    B,
    /// A zero of C (noise path).
    C,
}

/// A pole and a zero closer than the cancellation threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cancellation {
    /// The pole.
    pub pole: Root,
    /// The zero.
    pub zero: Root,
    /// B or C.
    pub kind: ZeroKind,
    /// |pole − zero|.
    pub distance: f64,
}

fn roots_with_std(
    p: &[f64],
    cov: Option<Vec<Vec<f64>>>,
    monic: bool,
) -> Result<Vec<Root>, IdentError> {
    // The z-roots of zⁿ·P(z⁻¹); an all-zero polynomial (a vanished B) has none.
    let poly = Poly::from_descending(p);
    let r = if poly.is_zero() {
        Vec::new()
    } else {
        roots_by_modulus(&poly)?
    };
    let n = p.len() - 1;
    Ok(r.into_iter()
        .map(|z| {
            let std = cov.as_ref().and_then(|s| {
                // P'(z)
                let mut d = C64::new(0.0, 0.0);
                for (i, &c) in p.iter().enumerate().take(n) {
                    d += c * (n - i) as f64 * z.powu((n - i - 1) as u32);
                }
                if d.norm() < 1e-12 {
                    return None;
                }
                let first = usize::from(monic);
                let g: Vec<C64> = (first..=n).map(|i| -z.powu((n - i) as u32) / d).collect();
                let mut v = 0.0;
                for (a, ga) in g.iter().enumerate() {
                    for (b, gb) in g.iter().enumerate() {
                        v += (ga * gb.conj()).re * s[a][b];
                    }
                }
                Some(v.max(0.0).sqrt()).filter(|x| x.is_finite())
            });
            Root {
                re: z.re,
                im: z.im,
                abs: z.norm(),
                std,
            }
        })
        .collect())
}

fn sub_cov(m: &Model, start: usize, len: usize) -> Option<Vec<Vec<f64>>> {
    if m.covariance.is_empty() {
        return None;
    }
    Some(
        (start..start + len)
            .map(|i| m.covariance[i][start..start + len].to_vec())
            .collect(),
    )
}

/// Poles, zeros and noise zeros with their first-order standard deviations.
pub fn poles_zeros(m: &Model) -> Result<PoleZero, IdentError> {
    let (na, nb, nc) = (m.na(), m.nb(), m.nc());
    Ok(PoleZero {
        poles: roots_with_std(&m.a, sub_cov(m, 0, na), true)?,
        zeros: roots_with_std(&m.b, sub_cov(m, na, nb), false)?,
        noise_zeros: roots_with_std(&m.c, sub_cov(m, na + nb, nc), true)?,
    })
}

/// Pole–zero pairs closer than `threshold` (each pole paired with its nearest zero of B and
/// of C).
pub fn cancellations(pz: &PoleZero, threshold: f64) -> Vec<Cancellation> {
    let mut out = Vec::new();
    for p in &pz.poles {
        for (kind, zs) in [(ZeroKind::B, &pz.zeros), (ZeroKind::C, &pz.noise_zeros)] {
            let best = zs
                .iter()
                .map(|z| (z, ((p.re - z.re).powi(2) + (p.im - z.im).powi(2)).sqrt()))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((z, d)) = best.filter(|b| b.1 < threshold) {
                out.push(Cancellation {
                    pole: *p,
                    zero: *z,
                    kind,
                    distance: d,
                });
            }
        }
    }
    out
}

/// Bode data of the input path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrequencyResponse {
    /// Angular frequencies (rad/s).
    pub w: Vec<f64>,
    /// Magnitude (dB).
    pub mag_db: Vec<f64>,
    /// Phase (deg), unwrapped.
    pub phase_deg: Vec<f64>,
}

/// Frequency response on `n` log-spaced points from 10⁻³·π/ts to π/ts rad/s.
pub fn frequency_response(m: &Model, n: usize) -> FrequencyResponse {
    let n = n.max(2);
    let wn = std::f64::consts::PI / m.ts;
    let w: Vec<f64> = (0..n)
        .map(|k| wn * 10f64.powf(-3.0 + 3.0 * k as f64 / (n - 1) as f64))
        .collect();
    let eval = |p: &[f64], z1: C64| {
        p.iter()
            .rev()
            .fold(C64::new(0.0, 0.0), |acc, &c| acc * z1 + c)
    };
    let mut mag_db = Vec::with_capacity(n);
    let mut phase_deg: Vec<f64> = Vec::with_capacity(n);
    for &wk in &w {
        let z1 = C64::from_polar(1.0, -wk * m.ts); // q⁻¹ = e^{−jωts}
        let g = eval(&m.b, z1) / eval(&m.a, z1) * z1.powu(m.nk as u32);
        mag_db.push(20.0 * g.norm().max(1e-300).log10());
        let mut ph = g.arg().to_degrees();
        if let Some(&last) = phase_deg.last() {
            while ph - last > 180.0 {
                ph -= 360.0;
            }
            while ph - last < -180.0 {
                ph += 360.0;
            }
        }
        phase_deg.push(ph);
    }
    FrequencyResponse {
        w,
        mag_db,
        phase_deg,
    }
}

/// A sample correlation function with its 99 % bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Correlation {
    /// Lags (samples).
    pub lags: Vec<i64>,
    /// Normalised correlation at each lag.
    pub values: Vec<f64>,
    /// 99 % bound 2.576/√N.
    pub bound: f64,
    /// Lags (other than 0 for an autocorrelation) outside the bound.
    pub outside: usize,
}

/// Residual autocorrelation at lags 0…max_lag.
pub fn residual_acf(eps: &[f64], max_lag: usize) -> Correlation {
    let n = eps.len();
    let r0: f64 = eps
        .iter()
        .map(|e| e * e)
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let max_lag = max_lag.min(n.saturating_sub(1));
    let values: Vec<f64> = (0..=max_lag)
        .map(|k| eps[k..].iter().zip(eps).map(|(a, b)| a * b).sum::<f64>() / r0)
        .collect();
    let bound = Z99 / (n.max(1) as f64).sqrt();
    let outside = values.iter().skip(1).filter(|v| v.abs() > bound).count();
    Correlation {
        lags: (0..=max_lag as i64).collect(),
        values,
        bound,
        outside,
    }
}

/// Cross-correlation of residuals with the (mean-removed) input, lags −max_lag…max_lag; `u`
/// is aligned with `eps` (same length, same rows).
pub fn input_residual_ccf(u: &[f64], eps: &[f64], max_lag: usize) -> Correlation {
    let n = eps.len().min(u.len());
    let um = data::mean(&u[..n]);
    let ud: Vec<f64> = u[..n].iter().map(|v| v - um).collect();
    let den = (eps[..n].iter().map(|e| e * e).sum::<f64>() * ud.iter().map(|v| v * v).sum::<f64>())
        .sqrt()
        .max(f64::MIN_POSITIVE);
    let max_lag = max_lag.min(n.saturating_sub(1));
    let mut lags = Vec::new();
    let mut values = Vec::new();
    for tau in -(max_lag as i64)..=(max_lag as i64) {
        let mut s = 0.0;
        for (t, e) in eps[..n].iter().enumerate() {
            let j = t as i64 - tau;
            if j >= 0 && (j as usize) < n {
                s += e * ud[j as usize];
            }
        }
        lags.push(tau);
        values.push(s / den);
    }
    let bound = Z99 / (n.max(1) as f64).sqrt();
    let outside = values.iter().filter(|v| v.abs() > bound).count();
    Correlation {
        lags,
        values,
        bound,
        outside,
    }
}

/// The Ljung–Box test of residual whiteness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Whiteness {
    /// Q statistic.
    pub q: f64,
    /// Lags m (= degrees of freedom).
    pub lags: usize,
    /// 99 % quantile of χ²(m).
    pub threshold: f64,
    /// Q < threshold.
    pub white: bool,
}

/// Ljung–Box test with m = min(20, N/4) lags at the 99 % level (module header).
pub fn ljung_box(eps: &[f64]) -> Whiteness {
    let n = eps.len();
    let m = 20.min(n / 4).max(1);
    let acf = residual_acf(eps, m);
    let nf = n as f64;
    let q = nf
        * (nf + 2.0)
        * acf
            .values
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, r)| r * r / (nf - k as f64))
            .sum::<f64>();
    let mf = m as f64;
    let h = 2.0 / (9.0 * mf);
    let threshold = mf * (1.0 - h + 2.326_347_874 * h.sqrt()).powi(3);
    Whiteness {
        q,
        lags: m,
        threshold,
        white: q < threshold,
    }
}

/// Everything [`validate`] reports about a model on one window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Dataset rows used.
    pub start: usize,
    /// One past the last row used.
    pub end: usize,
    /// Poles and zeros.
    pub pole_zero: PoleZero,
    /// Near pole–zero cancellations (threshold [`CANCELLATION_DISTANCE`]).
    pub cancellations: Vec<Cancellation>,
    /// All poles strictly inside the unit circle.
    pub stable: bool,
    /// All noise zeros strictly inside the unit circle (invertible noise model).
    pub noise_min_phase: bool,
    /// Frequency response, 200 points.
    pub frequency: FrequencyResponse,
    /// Residual ACF, lags 0…25.
    pub acf: Correlation,
    /// Input–residual CCF, lags −25…25.
    pub ccf: Correlation,
    /// Ljung–Box whiteness test.
    pub whiteness: Whiteness,
    /// RMSE, AIC, BIC, FPE and simulation fit % on the window.
    pub scores: Scores,
}

/// Validate `m` on dataset rows `range` (use fresh data: a validation window or another
/// record).
pub fn validate(m: &Model, ds: &Dataset, range: Range<usize>) -> Result<Report, IdentError> {
    let scores = criteria::scores(m, ds, range.clone())?;
    let w = data::window(ds, Some(range), false, m.offsets())?;
    let eps = criteria::prediction_errors(m, &w.u, &w.y);
    let n0 = criteria::model_n0(m);
    let pole_zero = poles_zeros(m)?;
    Ok(Report {
        start: w.start,
        end: w.end,
        cancellations: cancellations(&pole_zero, CANCELLATION_DISTANCE),
        stable: q_inv_stable(&m.a),
        noise_min_phase: q_inv_stable(&m.c),
        pole_zero,
        frequency: frequency_response(m, 200),
        acf: residual_acf(&eps, CORRELATION_LAGS),
        ccf: input_residual_ccf(&w.u[n0..], &eps, CORRELATION_LAGS),
        whiteness: ljung_box(&eps),
        scores,
    })
}
