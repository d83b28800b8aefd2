//! ARMAX(na, nb, nc, nk) by the prediction-error method.
//!
//! A(q⁻¹) y(t) = B(q⁻¹) q⁻ⁿᵏ u(t) + C(q⁻¹) e(t). For t = n₀ … L−1 of the window
//! (n₀ = max(na, nk+nb−1)) the prediction error is ε(t) = w(t)/C with
//! w = A y − B q⁻ⁿᵏ u, i.e. ε(t) = w(t) − Σₖ cₖ ε(t−k), started from nc unknown initial
//! values ε(n₀−k) = xₖ that are estimated with θ (MATLAB's "estimate initial condition"): with
//! a C root near −1 the 1/C transient would otherwise bias c and inflate the loss.
//!
//! Minimise Σ ε² over ϑ = [a₁…a_na, b₀…b_{nb−1}, c₁…c_nc, x₁…x_nc] by Levenberg–Marquardt
//! (Marquardt scaling by diag(JᵀJ)) with the analytic Jacobian: C ∂ε/∂aᵢ = y(t−i),
//! C ∂ε/∂bⱼ = −u(t−nk−j), C ∂ε/∂cₖ = −ε(t−k), C ∂ε/∂xₘ = 0 with a unit initial state — the
//! regressors filtered by 1/C. Start: a high-order ARX (orders 2·max(na,nb,nc)+4) gives
//! residuals ê, then the pseudo-linear regression of y on [−y, u, ê] lags gives (A, B, C)
//! (Hannan–Rissanen). Every trial C is made stable by reflecting roots on or outside the unit
//! circle (radius capped at 0.999). Stop when the Gauss–Newton step promises a relative loss
//! improvement below `tolerance` (converged), when no damped step lowers the loss
//! (converged at a stationary point), or at `max_iterations` (not converged, reported).
//! λ = Σε²/(N − dim ϑ); cov θ = λ (JᵀJ)⁻¹ (θ block) at the optimum; V = Σε²/N.

use nalgebra::{Cholesky, DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::IdentError;
use super::arx::{arx_ls, arx_n0, check_samples, lstsq, with_statistics};
use super::data::{self, FitOptions, MAX_DELAY, MAX_ORDER};
use super::model::{EstimationInfo, Model, Structure};
use super::roots;
use crate::experiment::Dataset;

/// An ARMAX model structure A y = B q⁻ⁿᵏ u + C e, orders as MATLAB `armax(data,[na nb nc nk])`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArmaxSpec {
    /// Order of A (0..=10).
    pub na: usize,
    /// Number of B coefficients (1..=10).
    pub nb: usize,
    /// Order of C (0..=10).
    pub nc: usize,
    /// Input delay in samples (0 = direct feedthrough).
    pub nk: usize,
}

impl ArmaxSpec {
    /// Estimate on the rows after the warm-up, raw data, default optimiser settings.
    pub fn fit(&self, ds: &Dataset) -> Result<Model, IdentError> {
        self.fit_with(ds, &FitOptions::default())
    }

    /// Estimate with explicit options (window, detrending, iteration cap, tolerance).
    pub fn fit_with(&self, ds: &Dataset, opts: &FitOptions) -> Result<Model, IdentError> {
        let &Self { na, nb, nc, nk } = self;
        data::check_order("na", na, 0, MAX_ORDER)?;
        data::check_order("nb", nb, 1, MAX_ORDER)?;
        data::check_order("nc", nc, 0, MAX_ORDER)?;
        data::check_order("nk", nk, 0, MAX_DELAY)?;
        let w = data::window(ds, opts.range.clone(), opts.detrend, None)?;
        let n0 = arx_n0(na, nb, nk);
        check_samples(w.u.len(), n0, na + nb + 2 * nc)?;
        data::check_excitation(&w, nb)?;
        let prob = Problem {
            u: &w.u,
            y: &w.y,
            na,
            nb,
            nc,
            nk,
            n0,
        };
        let th0 = prob.start()?;
        let sol = prob.lm(th0, opts.max_iterations, opts.tolerance)?;
        let n = prob.n();
        let ssr = sol.loss;
        let dim = prob.dim();
        let lambda = ssr / (n - dim) as f64;
        let d = na + nb + nc;
        let cov = sol.cov_unscaled.view((0, 0), (d, d)).into_owned() * lambda;
        let th = &sol.theta;
        let mut a = vec![1.0];
        a.extend_from_slice(&th[..na]);
        let b = th[na..na + nb].to_vec();
        let mut c = vec![1.0];
        c.extend_from_slice(&th[na + nb..d]);
        let info = EstimationInfo {
            method: "armax-pem".into(),
            start: w.start,
            end: w.end,
            n_errors: n,
            detrend: w.offsets,
            iterations: sol.iterations,
            converged: sol.converged,
        };
        with_statistics(
            Structure::Armax,
            ds.ts,
            nk,
            (a, b, c),
            &cov,
            lambda,
            ssr / n as f64,
            info,
        )
    }
}

/// The optimiser's outcome.
struct Solution {
    theta: Vec<f64>,
    loss: f64,
    cov_unscaled: DMatrix<f64>,
    iterations: usize,
    converged: bool,
}

/// One PEM problem on a window.
struct Problem<'a> {
    u: &'a [f64],
    y: &'a [f64],
    na: usize,
    nb: usize,
    nc: usize,
    nk: usize,
    n0: usize,
}

impl Problem<'_> {
    fn n(&self) -> usize {
        self.y.len() - self.n0
    }

    /// Dimension of ϑ (θ plus the nc initial states).
    fn dim(&self) -> usize {
        self.na + self.nb + 2 * self.nc
    }

    /// Equation error w(t) = A y − B u, t = n₀…L−1.
    fn w(&self, th: &[f64]) -> Vec<f64> {
        let (na, nb) = (self.na, self.nb);
        (self.n0..self.y.len())
            .map(|t| {
                let mut v = self.y[t];
                for i in 0..na {
                    v += th[i] * self.y[t - 1 - i];
                }
                for j in 0..nb {
                    v -= th[na + j] * self.u[t - self.nk - j];
                }
                v
            })
            .collect()
    }

    /// Prediction errors for ϑ.
    fn eps(&self, th: &[f64]) -> Vec<f64> {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        let c = &th[na + nb..na + nb + nc];
        let x = &th[na + nb + nc..];
        let mut e = self.w(th);
        for t in 0..e.len() {
            let mut v = e[t];
            for k in 1..=nc {
                let prev = if t >= k { e[t - k] } else { x[k - t - 1] };
                v -= c[k - 1] * prev;
            }
            e[t] = v;
        }
        e
    }

    /// J = ∂ε/∂ϑ (N × dim), column by column (module header).
    fn jacobian(&self, th: &[f64], e: &[f64]) -> DMatrix<f64> {
        let (na, nb, nc, n0, nk) = (self.na, self.nb, self.nc, self.n0, self.nk);
        let n = self.n();
        let dim = self.dim();
        let c = &th[na + nb..na + nb + nc];
        let x = &th[na + nb + nc..];
        let mut jm = DMatrix::<f64>::zeros(n, dim);
        let js = jm.as_mut_slice();
        // d(t) = src(t) − Σ c_k d(t−k), with pre-sample values `pre` (pre[k-1] = d(−k)).
        let filt = |col: &mut [f64], src: &dyn Fn(usize) -> f64, pre: &[f64]| {
            for t in 0..n {
                let mut v = src(t);
                for k in 1..=nc {
                    let prev = if t >= k {
                        col[t - k]
                    } else {
                        pre.get(k - t - 1).copied().unwrap_or(0.0)
                    };
                    v -= c[k - 1] * prev;
                }
                col[t] = v;
            }
        };
        let none: [f64; 0] = [];
        for i in 0..na {
            let col = &mut js[i * n..(i + 1) * n];
            filt(col, &|t| self.y[t + n0 - 1 - i], &none);
        }
        for j in 0..nb {
            let col = &mut js[(na + j) * n..(na + j + 1) * n];
            filt(col, &|t| -self.u[t + n0 - nk - j], &none);
        }
        for k in 1..=nc {
            let idx = na + nb + k - 1;
            let col = &mut js[idx * n..(idx + 1) * n];
            filt(
                col,
                &|t| -(if t >= k { e[t - k] } else { x[k - t - 1] }),
                &none,
            );
        }
        for m in 0..nc {
            let idx = na + nb + nc + m;
            let mut pre = vec![0.0; nc];
            pre[m] = 1.0;
            let col = &mut js[idx * n..(idx + 1) * n];
            filt(col, &|_| 0.0, &pre);
        }
        jm
    }

    /// Start value: high-order ARX, then pseudo-linear regression (Hannan–Rissanen).
    fn start(&self) -> Result<Vec<f64>, IdentError> {
        let (na, nb, nc, nk) = (self.na, self.nb, self.nc, self.nk);
        let mut th = vec![0.0; self.dim()];
        let plain = arx_ls(self.u, self.y, na, nb, nk)?;
        th[..na + nb].copy_from_slice(plain.theta.as_slice());
        if nc == 0 {
            return Ok(th);
        }
        let len = self.y.len();
        let mut nh = 2 * na.max(nb).max(nc) + 4;
        // Keep the long ARX well determined.
        while nh > 1 && len < arx_n0(nh, nh, nk) + 4 * (2 * nh) {
            nh -= 1;
        }
        let Ok(long) = arx_ls(self.u, self.y, nh, nh, nk) else {
            return Ok(th);
        };
        let h0 = arx_n0(nh, nh, nk);
        let mut ehat = vec![0.0; len];
        ehat[h0..].copy_from_slice(long.resid.as_slice());
        let s0 = (h0 + nc).max(self.n0);
        if len <= s0 + 2 * (na + nb + nc) {
            return Ok(th);
        }
        let rows = len - s0;
        let p = na + nb + nc;
        let phi = DMatrix::from_fn(rows, p, |r, j| {
            let t = r + s0;
            if j < na {
                -self.y[t - 1 - j]
            } else if j < na + nb {
                self.u[t - nk - (j - na)]
            } else {
                ehat[t - 1 - (j - na - nb)]
            }
        });
        let rhs = DVector::from_column_slice(&self.y[s0..]);
        if let Ok(sol) = lstsq(phi, &rhs) {
            let cand = sol.theta.as_slice();
            if cand.iter().all(|v| v.is_finite()) {
                th[..p].copy_from_slice(cand);
                self.stabilise(&mut th)?;
            }
        }
        Ok(th)
    }

    /// Reflect unstable C roots of ϑ in place.
    fn stabilise(&self, th: &mut [f64]) -> Result<(), IdentError> {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        if nc == 0 {
            return Ok(());
        }
        let mut c = vec![1.0];
        c.extend_from_slice(&th[na + nb..na + nb + nc]);
        if !roots::is_stable(&c) {
            let r = roots::reflect_unstable(&c)?;
            th[na + nb..na + nb + nc].copy_from_slice(&r[1..]);
        }
        Ok(())
    }

    /// Levenberg–Marquardt from ϑ₀.
    fn lm(&self, mut th: Vec<f64>, max_iter: usize, tol: f64) -> Result<Solution, IdentError> {
        let dim = self.dim();
        let mut e = self.eps(&th);
        let mut loss = sumsq(&e);
        if !loss.is_finite() {
            return Err(IdentError::Numerical("ARMAX start value"));
        }
        let mut mu = 1e-3;
        let mut converged = false;
        let mut iterations = 0;
        let mut jm = self.jacobian(&th, &e);
        for it in 0..max_iter {
            iterations = it + 1;
            let h = jm.tr_mul(&jm);
            let g = jm.tr_mul(&DVector::from_column_slice(&e));
            let dg: Vec<f64> = (0..dim).map(|i| h[(i, i)]).collect();
            let dmax = dg.iter().fold(0.0f64, |m, v| m.max(*v));
            let floor = 1e-14 * dmax.max(f64::MIN_POSITIVE);
            // Expected improvement of the undamped Gauss–Newton step.
            if let Some(delta) = solve_damped(&h, &g, &dg, 1e-12, floor) {
                let pred = -delta.dot(&g);
                if pred <= tol * loss {
                    converged = true;
                    break;
                }
            }
            let mut accepted = false;
            while mu < 1e12 {
                if let Some(delta) = solve_damped(&h, &g, &dg, mu, floor) {
                    let mut cand: Vec<f64> = th.iter().zip(delta.iter()).map(|(a, d)| a + d).collect();
                    self.stabilise(&mut cand)?;
                    let ec = self.eps(&cand);
                    let lc = sumsq(&ec);
                    if lc.is_finite() && lc < loss {
                        th = cand;
                        e = ec;
                        loss = lc;
                        mu = (mu * 0.1).max(1e-12);
                        accepted = true;
                        break;
                    }
                }
                mu *= 10.0;
            }
            if !accepted {
                // No damped step lowers the loss: a stationary point to working precision.
                converged = true;
                break;
            }
            jm = self.jacobian(&th, &e);
        }
        if !converged {
            jm = self.jacobian(&th, &e);
        }
        let cov_unscaled = inverse_normal(&jm)?;
        Ok(Solution {
            theta: th,
            loss,
            cov_unscaled,
            iterations,
            converged,
        })
    }
}

fn sumsq(e: &[f64]) -> f64 {
    e.iter().map(|v| v * v).sum()
}

/// Solve (H + μ diag(H)) δ = −g by Cholesky, `None` if not positive definite.
fn solve_damped(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    dg: &[f64],
    mu: f64,
    floor: f64,
) -> Option<DVector<f64>> {
    let mut m = h.clone();
    for (i, d) in dg.iter().enumerate() {
        m[(i, i)] += mu * d.max(floor);
    }
    let ch = Cholesky::new(m)?;
    let d = ch.solve(&(-g));
    d.iter().all(|v| v.is_finite()).then_some(d)
}

/// (JᵀJ)⁻¹ through the column-scaled Cholesky factor, or the SVD pseudo-inverse when the
/// information matrix is singular (over-parameterised orders with cancelling roots).
fn inverse_normal(j: &DMatrix<f64>) -> Result<DMatrix<f64>, IdentError> {
    let p = j.ncols();
    let h = j.tr_mul(j);
    let s: Vec<f64> = (0..p)
        .map(|i| {
            let v = h[(i, i)].sqrt();
            if v > 0.0 { v } else { 1.0 }
        })
        .collect();
    let hs = DMatrix::from_fn(p, p, |i, k| h[(i, k)] / (s[i] * s[k]));
    let inv = match Cholesky::new(hs.clone()) {
        Some(ch) => ch.inverse(),
        None => hs
            .svd(true, true)
            .pseudo_inverse(1e-12)
            .map_err(|_| IdentError::Numerical("parameter covariance (SVD)"))?,
    };
    let out = DMatrix::from_fn(p, p, |i, k| inv[(i, k)] / (s[i] * s[k]));
    if out.iter().all(|v| v.is_finite()) {
        Ok(out)
    } else {
        Err(IdentError::Numerical("parameter covariance"))
    }
}
