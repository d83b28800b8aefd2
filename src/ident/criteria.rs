//! Fit criteria of a model on a window of data: one-step prediction errors, simulation, and
//! the scores of docs/architecture.md §3.
//!
//! One-step predictor (ARMAX, ARX with C = 1): ε(t) = (A y − B q⁻ⁿᵏ u)(t) / C for
//! t = n₀ … L−1, n₀ = max(na, nk+nb−1) (no regressor before the window); the nc initial
//! states x of the 1/C filter (the pre-sample innovations) are estimated as the PEM estimator
//! does, minimising Σ ε² + Σ x² (their N(0, λ) prior), so the start-up transient of a C with
//! a root near −1 does not inflate the loss.
//! V = (1/N) Σ ε², N = L − n₀, d = na + nb + nc:
//! RMSE = √V, AIC = N ln V + 2d, BIC = N ln V + d ln N, FPE = V (1 + d/N)/(1 − d/N).
//! Simulation: ŷ = (B/A) q⁻ⁿᵏ u from t = 0 with the input before the window held at u(0) and
//! the na initial output states estimated by least squares (MATLAB `compare`, initial
//! condition "estimate"); fit % = 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖). Units: y in cm, V in cm².

use std::ops::Range;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::IdentError;
use super::arx::lstsq_opt;
use super::data::{self, Window};
use super::model::Model;
use super::structured::{axpy_many, columns_lstsq, filter_inv_c, free_responses, prior_states};
use crate::experiment::Dataset;

/// Criteria of one model on one window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Number of one-step prediction errors N.
    pub n: usize,
    /// Number of parameters d = na + nb + nc.
    pub d: usize,
    /// V = (1/N) Σ ε² (cm²).
    pub v: f64,
    /// √V (cm).
    pub rmse: f64,
    /// N ln V + 2d.
    pub aic: f64,
    /// N ln V + d ln N.
    pub bic: f64,
    /// V (1 + d/N)/(1 − d/N) (cm²).
    pub fpe: f64,
    /// Simulation fit % (MATLAB `compare` style); `None` when the simulation diverges
    /// (unstable A).
    pub fit: Option<f64>,
}

/// Rows consumed by the lags of the model's predictor.
pub(crate) fn model_n0(m: &Model) -> usize {
    m.na().max(m.nk + m.nb() - 1)
}

/// w(t) = A y − B q⁻ⁿᵏ u for t = n₀ … L−1 (length L − n₀), one axpy per coefficient.
pub(crate) fn equation_error(m: &Model, u: &[f64], y: &[f64]) -> Vec<f64> {
    let n0 = model_n0(m);
    if y.len() <= n0 || u.len() < y.len() {
        return Vec::new();
    }
    let n = y.len() - n0;
    let mut w = y[n0..].to_vec();
    let mut terms: Vec<(f64, &[f64])> = Vec::with_capacity(m.a.len() + m.b.len());
    for (i, ai) in m.a.iter().enumerate().skip(1) {
        terms.push((*ai, &y[n0 - i..n0 - i + n]));
    }
    for (j, bj) in m.b.iter().enumerate() {
        let s = n0 - m.nk - j;
        terms.push((-bj, &u[s..s + n]));
    }
    axpy_many(&mut w, &terms);
    w
}

/// One-step prediction errors on a window, initial states of 1/C estimated (module header):
/// ε = ε₀ + G x with ε₀ the zero-state response, G the free responses of 1/C and
/// x = −(GᵀG + I)⁻¹ Gᵀ ε₀, the minimiser of Σ ε² + Σ x².
pub fn prediction_errors(m: &Model, u: &[f64], y: &[f64]) -> Vec<f64> {
    let w = equation_error(m, u, y);
    let c = &m.c[1..];
    let nc = c.len();
    let mut e = vec![0.0; w.len()];
    filter_inv_c(c, &mut e, &w, &[]);
    if nc == 0 || w.len() <= 2 * nc {
        return e;
    }
    if let Some((x, g)) = prior_states(c, &e) {
        for (k, xk) in x.iter().enumerate() {
            for (d, gv) in e.iter_mut().zip(g.col(k)) {
                *d += xk * gv;
            }
        }
    }
    e
}

/// Simulated output (B/A) q⁻ⁿᵏ u on a window; when `y` is given, the na initial output states
/// are fitted to it by least squares, else they are zero. The free responses F of 1/A come
/// from the shift recursion and the states from the column-scaled normal equations of
/// min ‖y − ŷ₀ − F x‖; when those are ill-conditioned (slow, nearly collinear responses) by QR.
pub fn simulate(m: &Model, u: &[f64], y: Option<&[f64]>) -> Vec<f64> {
    let na = m.na();
    let l = u.len();
    let u0 = u.first().copied().unwrap_or(0.0);
    // v(t) = Σ b_j u(t − nk − j), the input before the window held at u(0).
    let mut v = vec![0.0; l];
    for (j, bj) in m.b.iter().enumerate() {
        let s = (m.nk + j).min(l);
        for d in &mut v[..s] {
            *d += bj * u0;
        }
        for (d, x) in v[s..].iter_mut().zip(u) {
            *d += bj * x;
        }
    }
    let a = &m.a[1..];
    let mut base = vec![0.0; l];
    filter_inv_c(a, &mut base, &v, &[]);
    let Some(y) = y else {
        return base;
    };
    if na == 0 || l <= 2 * na {
        return base;
    }
    let f = free_responses(a, l);
    let rhs: Vec<f64> = y.iter().zip(&base).map(|(a, b)| a - b).collect();
    let x = columns_lstsq(&f, na, &rhs).unwrap_or_else(|| {
        let fm = DMatrix::from_fn(l, na, |t, k| f.col(k)[t]);
        match lstsq_opt(fm, &DVector::from_column_slice(&rhs), false) {
            Ok(sol) => sol.theta.iter().copied().collect(),
            Err(_) => vec![0.0; na],
        }
    });
    if x.iter().all(|v| v.is_finite()) {
        for (k, xk) in x.iter().enumerate() {
            for (d, fv) in base.iter_mut().zip(f.col(k)) {
                *d += xk * fv;
            }
        }
    }
    base
}

/// MATLAB `compare` fit %: 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖).
pub fn fit_percent(y: &[f64], yhat: &[f64]) -> f64 {
    let m = data::mean(y);
    let num: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b).powi(2)).sum();
    let den: f64 = y.iter().map(|a| (a - m).powi(2)).sum();
    100.0 * (1.0 - (num / den.max(f64::MIN_POSITIVE)).sqrt())
}

/// AIC, BIC, FPE, RMSE from prediction errors and the parameter count.
pub fn scores_from_errors(eps: &[f64], d: usize, fit: Option<f64>) -> Scores {
    let n = eps.len();
    let v = eps.iter().map(|e| e * e).sum::<f64>() / n.max(1) as f64;
    let nf = n as f64;
    let lv = v.max(f64::MIN_POSITIVE).ln();
    let df = d as f64;
    let fpe = if d < n {
        v * (1.0 + df / nf) / (1.0 - df / nf)
    } else {
        f64::MAX
    };
    Scores {
        n,
        d,
        v,
        rmse: v.sqrt(),
        aic: nf * lv + 2.0 * df,
        bic: nf * lv + df * nf.max(1.0).ln(),
        fpe,
        fit,
    }
}

/// Scores of `m` on an already cut (and offset) window.
pub(crate) fn scores_on_window(m: &Model, w: &Window) -> Result<Scores, IdentError> {
    check_window(m, w)?;
    let eps = prediction_errors(m, &w.u, &w.y);
    scores_with_errors(m, w, &eps)
}

fn check_window(m: &Model, w: &Window) -> Result<(), IdentError> {
    let n0 = model_n0(m);
    if w.u.len() <= n0 + 1 {
        return Err(IdentError::NotEnoughSamples {
            needed: n0 + 2,
            found: w.u.len(),
        });
    }
    Ok(())
}

/// [`scores_on_window`] with the window's prediction errors `eps` already computed.
pub(crate) fn scores_with_errors(m: &Model, w: &Window, eps: &[f64]) -> Result<Scores, IdentError> {
    check_window(m, w)?;
    let yhat = simulate(m, &w.u, Some(&w.y));
    let fit = Some(fit_percent(&w.y, &yhat)).filter(|f| f.is_finite() && *f > -1e6);
    let s = scores_from_errors(eps, m.n_params(), fit);
    if [s.v, s.aic, s.bic, s.fpe].iter().all(|v| v.is_finite()) {
        Ok(s)
    } else {
        Err(IdentError::Numerical(
            "criteria (non-finite prediction errors)",
        ))
    }
}

/// Scores of `m` on dataset rows `range` (the model's detrending means are removed first).
pub fn scores(m: &Model, ds: &Dataset, range: Range<usize>) -> Result<Scores, IdentError> {
    if (m.ts - ds.ts).abs() > 1e-9 * m.ts {
        return Err(IdentError::SampleTimeMismatch {
            expected: m.ts,
            found: ds.ts,
        });
    }
    let w = data::window(ds, Some(range), false, m.offsets())?;
    scores_on_window(m, &w)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::ident::model::Structure;

    fn model() -> Model {
        Model::from_polynomials(
            Structure::Armax,
            0.01,
            1,
            vec![1.0, -1.5, 0.7],
            vec![1.0, 0.5],
            vec![1.0, 0.8],
        )
        .unwrap()
    }

    #[test]
    fn criteria_follow_the_design_formulas() {
        let eps = [0.1, -0.2, 0.3, -0.1];
        let s = scores_from_errors(&eps, 2, None);
        let v: f64 = (0.01 + 0.04 + 0.09 + 0.01) / 4.0;
        assert!((s.v - v).abs() < 1e-15);
        assert!((s.aic - (4.0 * v.ln() + 4.0)).abs() < 1e-12);
        assert!((s.bic - (4.0 * v.ln() + 2.0 * 4f64.ln())).abs() < 1e-12);
        assert!((s.fpe - v * 1.5 / 0.5).abs() < 1e-15);
        assert!((fit_percent(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]) - 100.0).abs() < 1e-12);
        assert!(fit_percent(&[1.0, 2.0, 3.0], &[2.0, 2.0, 2.0]).abs() < 1e-12);
    }

    #[test]
    fn simulation_with_estimated_initial_states_reproduces_a_noise_free_output() {
        let m = model();
        let u: Vec<f64> = (0..200)
            .map(|k| if (k / 7) % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        // Output from nonzero initial conditions y(−1) = 2, y(−2) = −1 and u(<0) = u(0).
        let mut y = vec![0.0; 200];
        for t in 0..200 {
            let yp = |k: usize| {
                if t >= k {
                    y[t - k]
                } else if k - t == 1 {
                    2.0
                } else {
                    -1.0
                }
            };
            let up = |k: usize| if t >= k { u[t - k] } else { u[0] };
            y[t] = 1.5 * yp(1) - 0.7 * yp(2) + up(1) + 0.5 * up(2);
        }
        let yhat = simulate(&m, &u, Some(&y));
        assert!(y.iter().zip(&yhat).all(|(a, b)| (a - b).abs() < 1e-9));
        assert!((fit_percent(&y, &yhat) - 100.0).abs() < 1e-6);
    }

    #[test]
    fn prediction_errors_of_the_true_model_are_the_innovations() {
        let m = model();
        let n = 300;
        let u: Vec<f64> = (0..n).map(|k| ((k * 37) % 11) as f64 - 5.0).collect();
        let e: Vec<f64> = (0..n)
            .map(|k| (((k * 7919) % 13) as f64 - 6.0) * 0.01)
            .collect();
        let mut y = vec![0.0; n];
        for t in 2..n {
            y[t] =
                1.5 * y[t - 1] - 0.7 * y[t - 2] + u[t - 1] + 0.5 * u[t - 2] + e[t] + 0.8 * e[t - 1];
        }
        let eps = prediction_errors(&m, &u, &y);
        // After the 1/C transient (0.8^t) the errors equal e.
        for t in 60..eps.len() {
            assert!((eps[t] - e[t + 2]).abs() < 1e-4, "t {t}");
        }
    }
}
