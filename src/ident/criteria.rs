//! Fit criteria of a model on a window of data: one-step prediction errors, simulation, and
//! the scores of DESIGN.md §3.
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
use super::arx::lstsq;
use super::data::{self, Window};
use super::model::Model;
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

/// w(t) = A y − B q⁻ⁿᵏ u for t = n₀ … L−1 (length L − n₀).
pub(crate) fn equation_error(m: &Model, u: &[f64], y: &[f64]) -> Vec<f64> {
    let n0 = model_n0(m);
    (n0..y.len())
        .map(|t| {
            let mut w = y[t];
            for (i, ai) in m.a.iter().enumerate().skip(1) {
                w += ai * y[t - i];
            }
            for (j, bj) in m.b.iter().enumerate() {
                w -= bj * u[t - m.nk - j];
            }
            w
        })
        .collect()
}

/// Filter `w` by 1/C with the pre-sample outputs `x` (x[k−1] = ε(−k)).
pub(crate) fn inv_c_filter(c: &[f64], w: &[f64], x: &[f64]) -> Vec<f64> {
    let nc = c.len() - 1;
    let mut e = vec![0.0; w.len()];
    for t in 0..w.len() {
        let mut v = w[t];
        for k in 1..=nc {
            let prev = if t >= k { e[t - k] } else { x[k - t - 1] };
            v -= c[k] * prev;
        }
        e[t] = v;
    }
    e
}

/// One-step prediction errors on a window, initial states of 1/C estimated (module header).
pub fn prediction_errors(m: &Model, u: &[f64], y: &[f64]) -> Vec<f64> {
    let w = equation_error(m, u, y);
    let nc = m.nc();
    let zero = vec![0.0; nc];
    let e0 = inv_c_filter(&m.c, &w, &zero);
    if nc == 0 || w.len() <= 2 * nc {
        return e0;
    }
    // Free responses of 1/C to each initial state.
    let cols: Vec<Vec<f64>> = (0..nc)
        .map(|k| {
            let mut x = vec![0.0; nc];
            x[k] = 1.0;
            inv_c_filter(&m.c, &vec![0.0; w.len()], &x)
        })
        .collect();
    let n = w.len();
    let g = DMatrix::from_fn(n + nc, nc, |t, k| {
        if t < n {
            cols[k][t]
        } else {
            f64::from(t - n == k)
        }
    });
    let rhs = DVector::from_iterator(n + nc, e0.iter().map(|v| -v).chain(zero.iter().copied()));
    match lstsq(g, &rhs) {
        Ok(sol) => sol.resid.iter().take(n).map(|v| -v).collect(),
        Err(_) => e0,
    }
}

/// Simulated output (B/A) q⁻ⁿᵏ u on a window; when `y` is given, the na initial output states
/// are fitted to it by least squares, else they are zero.
pub fn simulate(m: &Model, u: &[f64], y: Option<&[f64]>) -> Vec<f64> {
    let na = m.na();
    let l = u.len();
    let u0 = u.first().copied().unwrap_or(0.0);
    let run = |x: &[f64], with_input: bool| {
        let mut out = vec![0.0; l];
        for t in 0..l {
            let mut v = 0.0;
            if with_input {
                for (j, bj) in m.b.iter().enumerate() {
                    let s = t as isize - (m.nk + j) as isize;
                    v += bj * if s >= 0 { u[s as usize] } else { u0 };
                }
            }
            for i in 1..=na {
                let prev = if t >= i { out[t - i] } else { x[i - t - 1] };
                v -= m.a[i] * prev;
            }
            out[t] = v;
        }
        out
    };
    let zero = vec![0.0; na];
    let base = run(&zero, true);
    let Some(y) = y else {
        return base;
    };
    if na == 0 || l <= 2 * na {
        return base;
    }
    let cols: Vec<Vec<f64>> = (0..na)
        .map(|k| {
            let mut x = vec![0.0; na];
            x[k] = 1.0;
            run(&x, false)
        })
        .collect();
    let f = DMatrix::from_fn(l, na, |t, k| cols[k][t]);
    let rhs = DVector::from_iterator(l, y.iter().zip(&base).map(|(a, b)| a - b));
    match lstsq(f, &rhs) {
        Ok(sol) => base
            .iter()
            .zip(rhs.iter().zip(sol.resid.iter()))
            .map(|(b, (r, e))| b + r - e)
            .collect(),
        Err(_) => base,
    }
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
