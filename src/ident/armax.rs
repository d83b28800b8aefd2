//! ARMAX(na, nb, nc, nk) by the prediction-error method.
//!
//! A(q⁻¹) y(t) = B(q⁻¹) q⁻ⁿᵏ u(t) + C(q⁻¹) e(t). For t = n₀ … L−1 of the window
//! (n₀ = max(na, nk+nb−1)) the prediction error is ε(t) = w(t)/C with
//! w = A y − B q⁻ⁿᵏ u, i.e. ε(t) = w(t) − Σₖ cₖ ε(t−k), started from nc unknown initial
//! values ε(n₀−k) = xₖ that are estimated with θ (MATLAB's "estimate initial condition"): with
//! a C root near −1 the 1/C transient would otherwise bias c and inflate the loss.
//!
//! The xₖ are the pre-sample innovations e(n₀−k) ~ N(0, λ), so the exact Gaussian likelihood
//! (conditional on the first n₀ outputs) is maximised by minimising
//! N ln S + ln det(I + GᵀG), S = Σ ε² + Σ x², G = ∂ε/∂x (the 1/C free responses). Without the
//! determinant term ĉ is biased towards the unit circle (by ≈ 0.2 CRB on the reference design);
//! with it the estimator reaches the bound. As in Ansley's method the objective is the sum of
//! squares of r̃ = f·[ε; x], f = det(I + GᵀG)^{1/(2N)}, minimised over
//! ϑ = [a₁…a_na, b₀…b_{nb−1}, c₁…c_nc, x₁…x_nc] by Levenberg–Marquardt (Marquardt scaling by
//! diag(J̃ᵀJ̃)) with the analytic Jacobian J̃ = f (J_r + r dᵀ), d = ∇ ln f, where J_r is: C ∂ε/∂aᵢ = y(t−i),
//! C ∂ε/∂bⱼ = −u(t−nk−j), C ∂ε/∂cₖ = −ε(t−k), C ∂ε/∂xₘ = 0 with a unit initial state — the
//! regressors filtered by 1/C. Start: a high-order ARX (orders max(na,nb)+nc+3) gives
//! residuals ê, then the pseudo-linear regression of y on [−y, u, ê] lags gives (A, B, C)
//! (Hannan–Rissanen). Every trial C is kept minimum phase with a margin: roots of modulus
//! ≥ 0.999 are reflected to 1/z̄ with the modulus capped at 0.999 (without the cap, over-fitted
//! orders spend most iterations creeping a C root towards the unit circle). Stop when the Gauss–Newton step promises a relative
//! improvement below `tolerance`, when three accepted steps in a row improve by less than
//! `tolerance` (relative; a minimum on the stability boundary of C, where the undamped step
//! points outside, ends this way), or when no damped step improves (all three: converged);
//! or at `max_iterations` (not converged, reported).
//! λ = Σε²/(N − dim ϑ); cov θ = λ (J_rᵀJ_r)⁻¹ (θ block) at the optimum; V = Σε²/N.

use nalgebra::{Cholesky, DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::IdentError;
use super::arx::{arx_ls_opt, arx_n0, check_samples, lstsq_fast, with_statistics};
use super::data::{self, FitOptions, MAX_DELAY, MAX_ORDER};
use super::model::{EstimationInfo, Model, Structure};
use super::roots;
use crate::experiment::Dataset;

/// An ARMAX model structure A y = B q⁻ⁿᵏ u + C e, orders as MATLAB `armax(data,[na nb nc nk])`.
///
/// ```
/// use softpid::experiment::Dataset;
/// use softpid::ident::ArmaxSpec;
///
/// // y(t) = 0.8 y(t−1) + 0.5 u(t−1) + e(t) + 0.6 e(t−1): A = 1 − 0.8q⁻¹, B = 0.5, C = 1 + 0.6q⁻¹.
/// let (mut s, n) = (7u64, 2000);
/// let mut rnd = || {
///     s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
///     (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
/// };
/// let u: Vec<f64> = (0..n).map(|_| if rnd() > 0.0 { 1.0 } else { -1.0 }).collect();
/// let e: Vec<f64> = (0..n).map(|_| 0.1 * rnd()).collect();
/// let mut y = vec![0.0; n];
/// for t in 1..n {
///     y[t] = 0.8 * y[t - 1] + 0.5 * u[t - 1] + e[t] + 0.6 * e[t - 1];
/// }
/// let data = Dataset::new(0.01, u, y).unwrap();
/// let m = ArmaxSpec { na: 1, nb: 1, nc: 1, nk: 1 }.fit(&data).unwrap();
/// let sd = m.std.as_ref().unwrap();
/// assert!((m.a[1] + 0.8).abs() < 4.0 * sd.a[1]);
/// assert!((m.c[1] - 0.6).abs() < 4.0 * sd.c[1]);
/// assert!(m.estimation.as_ref().unwrap().converged);
/// ```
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
        let neg_u: Vec<f64> = w.u.iter().map(|v| -v).collect();
        let prob = Problem {
            u: &w.u,
            y: &w.y,
            na,
            nb,
            nc,
            nk,
            n0,
            exact: false,
            neg_u: &neg_u,
        };
        let th0 = prob.start()?;
        // The exact likelihood is optimised from the start value directly: starting it from
        // the conditional optimum (biased towards the unit circle) lets it stick at the
        // stationary point of the likelihood at |c| = 1 more often.
        let sol = Problem {
            exact: opts.exact && nc > 0,
            ..prob
        }
        .lm(th0, opts.max_iterations, opts.tolerance)?;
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
#[derive(Clone, Copy)]
struct Problem<'a> {
    u: &'a [f64],
    y: &'a [f64],
    na: usize,
    nb: usize,
    nc: usize,
    nk: usize,
    n0: usize,
    /// Include the ln det term (exact likelihood); `false` = conditional likelihood with the
    /// x prior (Σε² + Σx²).
    exact: bool,
    /// −u, the source of the B columns of the Jacobian.
    neg_u: &'a [f64],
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
                for (i, ai) in th[..na].iter().enumerate() {
                    v += ai * self.y[t - 1 - i];
                }
                for (j, bj) in th[na..na + nb].iter().enumerate() {
                    v -= bj * self.u[t - self.nk - j];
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

    /// J_r = ∂[ε; x]/∂ϑ ((N + nc) × dim), column by column (module header): the top N rows
    /// are the regressors filtered by 1/C, the bottom nc rows the identity of the x prior.
    fn jacobian(&self, th: &[f64], e: &[f64]) -> DMatrix<f64> {
        let (na, nb, nc, n0, nk) = (self.na, self.nb, self.nc, self.n0, self.nk);
        let n = self.n();
        let rows = n + nc;
        let dim = self.dim();
        let c = &th[na + nb..na + nb + nc];
        let x = &th[na + nb + nc..];
        let mut jm = DMatrix::<f64>::zeros(rows, dim);
        let js = jm.as_mut_slice();
        // −ε extended backwards by the initial states: ext[nc + s] = −ε(s), ext[nc − m] = −x_m.
        let mut ext = vec![0.0; nc + n];
        for m in 1..=nc {
            ext[nc - m] = -x[m - 1];
        }
        for (d, v) in ext[nc..].iter_mut().zip(e) {
            *d = -v;
        }
        let zeros = vec![0.0; n];
        let none: [f64; 0] = [];
        for i in 0..na {
            let s0 = n0 - 1 - i;
            filter_inv_c(
                c,
                &mut js[i * rows..i * rows + n],
                &self.y[s0..s0 + n],
                &none,
            );
        }
        for j in 0..nb {
            let s0 = n0 - nk - j;
            let col = na + j;
            filter_inv_c(
                c,
                &mut js[col * rows..col * rows + n],
                &self.neg_u[s0..s0 + n],
                &none,
            );
        }
        for k in 1..=nc {
            let col = na + nb + k - 1;
            filter_inv_c(
                c,
                &mut js[col * rows..col * rows + n],
                &ext[nc - k..nc - k + n],
                &none,
            );
        }
        for m in 0..nc {
            let col = na + nb + nc + m;
            let mut pre = vec![0.0; nc];
            pre[m] = 1.0;
            filter_inv_c(c, &mut js[col * rows..col * rows + n], &zeros, &pre);
            js[col * rows + n + m] = 1.0;
        }
        jm
    }

    /// Start value: high-order ARX, then pseudo-linear regression (Hannan–Rissanen).
    fn start(&self) -> Result<Vec<f64>, IdentError> {
        let (na, nb, nc, nk) = (self.na, self.nb, self.nc, self.nk);
        let mut th = vec![0.0; self.dim()];
        let plain = |th: &mut Vec<f64>| -> Result<(), IdentError> {
            let fit = arx_ls_opt(self.u, self.y, na, nb, nk, false)?;
            th[..na + nb].copy_from_slice(fit.theta.as_slice());
            Ok(())
        };
        if nc == 0 {
            plain(&mut th)?;
            return Ok(th);
        }
        let len = self.y.len();
        let mut nh = na.max(nb) + nc + 3;
        // Keep the long ARX well determined.
        while nh > 1 && len < arx_n0(nh, nh, nk) + 4 * (2 * nh) {
            nh -= 1;
        }
        let Ok(long) = arx_ls_opt(self.u, self.y, nh, nh, nk, false) else {
            plain(&mut th)?;
            return Ok(th);
        };
        let h0 = arx_n0(nh, nh, nk);
        let mut ehat = vec![0.0; len];
        ehat[h0..].copy_from_slice(long.resid.as_slice());
        let s0 = (h0 + nc).max(self.n0);
        if len <= s0 + 2 * (na + nb + nc) {
            plain(&mut th)?;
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
        match lstsq_fast(phi, &rhs) {
            Ok(sol) if sol.theta.iter().all(|v| v.is_finite()) => {
                th[..p].copy_from_slice(sol.theta.as_slice());
                self.stabilise(&mut th)?;
            }
            _ => plain(&mut th)?,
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
        if !roots::within_radius(&c, roots::MAX_REFLECTED_RADIUS * (1.0 + 1e-9)) {
            let r = roots::reflect_unstable(&c)?;
            th[na + nb..na + nb + nc].copy_from_slice(&r[1..]);
        }
        Ok(())
    }

    /// Exact-likelihood objective pieces at ϑ (module header), `None` if not finite.
    fn evaluate(&self, th: &[f64]) -> Option<Eval> {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        let eps = self.eps(th);
        let x = &th[na + nb + nc..];
        let s = sumsq(&eps) + sumsq(x);
        let mut lndet = 0.0;
        if nc > 0 && self.exact {
            let c = &th[na + nb..na + nb + nc];
            let g = free_responses(c, eps.len());
            let m = DMatrix::from_fn(nc, nc, |i, k| {
                g[i].iter().zip(&g[k]).map(|(a, b)| a * b).sum::<f64>() + f64::from(i == k)
            });
            let ch = Cholesky::new(m)?;
            lndet = 2.0 * ch.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
        }
        let f = (lndet / (2.0 * eps.len() as f64)).exp();
        let obj = f * f * s;
        obj.is_finite().then_some(Eval { eps, f, obj })
    }

    /// Residuals r̃ = f·[ε; x] and their Jacobian J̃ = f (J_r + r dᵀ) (= J_r = ∂[ε; x]/∂ϑ in
    /// the conditional case).
    fn scaled_system(&self, th: &[f64], ev: &Eval) -> (DVector<f64>, DMatrix<f64>) {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        let n = ev.eps.len();
        let rows = n + nc;
        let mut jt = self.jacobian(th, &ev.eps);
        let x = &th[na + nb + nc..];
        let r = DVector::from_iterator(rows, ev.eps.iter().chain(x.iter()).copied());
        if !(self.exact && nc > 0) {
            return (r, jt);
        }
        let mut dcol: Vec<(usize, f64)> = Vec::with_capacity(nc);
        {
            let jr = &jt;
            // d ln det(I + GᵀG)/d c_k = 2 tr(M⁻¹ Gᵀ ∂G/∂c_k); G = the x columns of J_ε.
            let c = &th[na + nb..na + nb + nc];
            let g: Vec<&[f64]> = (0..nc)
                .map(|m| {
                    let idx = na + nb + nc + m;
                    &jr.as_slice()[idx * rows..idx * rows + n]
                })
                .collect();
            let mm = DMatrix::from_fn(nc, nc, |i, k| {
                g[i].iter().zip(g[k]).map(|(a, b)| a * b).sum::<f64>() + f64::from(i == k)
            });
            if let Some(minv) = Cholesky::new(mm)
                .map(|ch| ch.inverse())
                .filter(|_| self.exact)
            {
                // ⟨g_m', C⁻¹ s⟩ = ⟨C⁻ᵀ g_m', s⟩: one backward (adjoint) filter per m', then
                // q_m = Σ_m' M⁻¹[m, m'] C⁻ᵀ g_m' and tr_k = −Σ_m ⟨q_m, s_km⟩ with
                // s_km(t) = g_m(t−k) (t ≥ k) and the unit pre-sample value at t = k−1−m.
                let h: Vec<Vec<f64>> = g
                    .iter()
                    .map(|gm| {
                        let mut h = vec![0.0; n];
                        for t in (0..n).rev() {
                            let mut v = gm[t];
                            for (j, cj) in c.iter().enumerate() {
                                if let Some(hv) = h.get(t + j + 1) {
                                    v -= cj * hv;
                                }
                            }
                            h[t] = v;
                        }
                        h
                    })
                    .collect();
                let q: Vec<Vec<f64>> = (0..nc)
                    .map(|m| {
                        let mut qm = vec![0.0; n];
                        for (mp, hmp) in h.iter().enumerate() {
                            let w = minv[(m, mp)];
                            qm.iter_mut().zip(hmp).for_each(|(a, b)| *a += w * b);
                        }
                        qm
                    })
                    .collect();
                for k in 1..=nc {
                    let mut tr = 0.0;
                    for m in 0..nc {
                        let dot: f64 = q[m][k..].iter().zip(g[m]).map(|(a, b)| a * b).sum();
                        let pre = if m < k { q[m][k - 1 - m] } else { 0.0 };
                        tr -= dot + pre;
                    }
                    dcol.push((na + nb + k - 1, 2.0 * tr / (2.0 * n as f64)));
                }
            }
        }
        for (col, dj) in dcol {
            jt.column_mut(col).axpy(dj, &r, 1.0);
        }
        jt *= ev.f;
        (r * ev.f, jt)
    }

    /// Levenberg–Marquardt from ϑ₀ on the exact-likelihood least-squares form.
    fn lm(&self, mut th: Vec<f64>, max_iter: usize, tol: f64) -> Result<Solution, IdentError> {
        let dim = self.dim();
        let mut ev = self
            .evaluate(&th)
            .ok_or(IdentError::Numerical("ARMAX start value"))?;
        let mut mu = 1e-3;
        let mut converged = false;
        let mut iterations = 0;
        let mut stalled = 0;
        let (mut r, mut jm) = self.scaled_system(&th, &ev);
        for it in 0..max_iter {
            iterations = it + 1;
            let h = jm.tr_mul(&jm);
            let g = jm.tr_mul(&r);
            let dg: Vec<f64> = (0..dim).map(|i| h[(i, i)]).collect();
            let dmax = dg.iter().fold(0.0f64, |m, v| m.max(*v));
            let floor = 1e-14 * dmax.max(f64::MIN_POSITIVE);
            // Expected improvement of the (almost) undamped Gauss–Newton step.
            if let Some(delta) = solve_damped(&h, &g, &dg, 1e-12, floor) {
                let pred = -delta.dot(&g);
                if pred <= tol * ev.obj {
                    converged = true;
                    break;
                }
            }
            let mut accepted = false;
            while mu < 1e12 {
                if let Some(delta) = solve_damped(&h, &g, &dg, mu, floor) {
                    let mut cand: Vec<f64> =
                        th.iter().zip(delta.iter()).map(|(a, d)| a + d).collect();
                    self.stabilise(&mut cand)?;
                    if let Some(ec) = self.evaluate(&cand).filter(|ec| ec.obj < ev.obj) {
                        if ev.obj - ec.obj <= tol * ev.obj {
                            stalled += 1;
                        } else {
                            stalled = 0;
                        }
                        th = cand;
                        ev = ec;
                        mu = (mu * 0.1).max(1e-12);
                        accepted = true;
                        break;
                    }
                }
                mu *= 10.0;
            }
            if !accepted || stalled >= 3 {
                // No damped step lowers the objective, or three steps in a row lowered it by
                // less than `tol` (relative): a (possibly constrained) minimum.
                converged = true;
                break;
            }
            (r, jm) = self.scaled_system(&th, &ev);
        }
        // cov from the unscaled J_r (= J̃ in the conditional case).
        let cov_unscaled = if self.exact && self.nc > 0 {
            inverse_normal(&self.jacobian(&th, &ev.eps))?
        } else {
            inverse_normal(&jm)?
        };
        Ok(Solution {
            loss: sumsq(&ev.eps),
            theta: th,
            cov_unscaled,
            iterations,
            converged,
        })
    }
}

/// d(t) = src(t) − Σₖ cₖ d(t−k) into `col`, with pre-sample values `pre` (pre[k−1] = d(−k),
/// missing = 0).
fn filter_inv_c(c: &[f64], col: &mut [f64], src: &[f64], pre: &[f64]) {
    let nc = c.len();
    let n = col.len();
    let head = nc.min(n);
    for t in 0..head {
        let mut v = src[t];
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
    for t in head..n {
        let mut v = src[t];
        for (k, ck) in c.iter().enumerate() {
            v -= ck * col[t - k - 1];
        }
        col[t] = v;
    }
}

/// Objective pieces at one ϑ.
struct Eval {
    eps: Vec<f64>,
    /// det(I + GᵀG)^{1/(2N)}.
    f: f64,
    /// f² (Σε² + Σx²).
    obj: f64,
}

/// Free responses g_m of 1/C to a unit initial state ε(−m−1) = 1 (m = 0…nc−1).
pub(crate) fn free_responses(c: &[f64], n: usize) -> Vec<Vec<f64>> {
    let nc = c.len();
    (0..nc)
        .map(|m| {
            let mut g = vec![0.0; n];
            for t in 0..n {
                let mut v = 0.0;
                for (k, ck) in c.iter().enumerate() {
                    let lag = k + 1;
                    let prev = if t >= lag {
                        g[t - lag]
                    } else {
                        f64::from(lag - t - 1 == m)
                    };
                    v -= ck * prev;
                }
                g[t] = v;
            }
            g
        })
        .collect()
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn problem_data() -> (Vec<f64>, Vec<f64>) {
        let n = 300;
        let mut u = vec![0.0; n];
        let mut e = vec![0.0; n];
        let mut s: u64 = 12345;
        for k in 0..n {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            u[k] = if (s >> 40) & 1 == 1 { 1.0 } else { -1.0 };
            e[k] = ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2;
        }
        let mut y = vec![0.0; n];
        for t in 2..n {
            y[t] = 1.5 * y[t - 1] - 0.7 * y[t - 2]
                + 0.5 * u[t - 1]
                + 0.3 * u[t - 2]
                + e[t]
                + 0.8 * e[t - 1]
                + 0.1 * e[t - 2];
        }
        (u, y)
    }

    #[test]
    fn analytic_gradient_matches_finite_differences() {
        let (u, y) = problem_data();
        let neg_u: Vec<f64> = u.iter().map(|v| -v).collect();
        for (na, nb, nc) in [(2, 2, 1), (2, 2, 2), (3, 3, 3)] {
            let p = Problem {
                u: &u,
                y: &y,
                na,
                nb,
                nc,
                nk: 1,
                n0: arx_n0(na, nb, 1),
                exact: true,
                neg_u: &neg_u,
            };
            let mut th = p.start().unwrap();
            for (i, v) in th.iter_mut().enumerate() {
                *v += 0.01 * ((i * 7 % 5) as f64 - 2.0);
            }
            p.stabilise(&mut th).unwrap();
            let ev = p.evaluate(&th).unwrap();
            let (r, jt) = p.scaled_system(&th, &ev);
            let g = jt.tr_mul(&r) * 2.0;
            for i in 0..p.dim() {
                let h = 1e-6 * th[i].abs().max(1e-3);
                let mut tp = th.clone();
                tp[i] += h;
                let mut tm = th.clone();
                tm[i] -= h;
                let fd = (p.evaluate(&tp).unwrap().obj - p.evaluate(&tm).unwrap().obj) / (2.0 * h);
                assert!(
                    (fd - g[i]).abs() <= 1e-5 * (fd.abs() + g.norm()),
                    "({na},{nb},{nc}) param {i}: fd {fd} analytic {}",
                    g[i]
                );
            }
        }
    }
}
