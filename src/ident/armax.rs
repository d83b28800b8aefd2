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
//! (Hannan–Rissanen), and the initial states x set to their optimum for that (A, B, C)
//! (ε is affine in x). An accepted step that overshot (the parabola through φ(0), φ'(0), φ(1)
//! along it has its minimum inside (0.05, 0.95)) is replaced by that point when it is lower
//! (a quadratic line search; the PEM objective of over-parameterised orders is far from
//! quadratic, and the Gauss–Newton gain ratio there is ≈ 0.25). Every trial C is kept minimum phase with a margin: a step that would
//! take a root of C to modulus ≥ 0.999 is halved until it does not (a feasible backtrack);
//! if that fails, or for the start value, roots of modulus ≥ 0.999 are reflected to 1/z̄ with
//! the modulus capped at 0.999 (without the cap, over-fitted orders spend most iterations
//! creeping a C root towards the unit circle). Stop when the Gauss–Newton step promises a
//! relative improvement below `tolerance`, when three accepted steps in a row improve by less
//! than `tolerance` (relative), when one step that had to be cut back at the stability margin
//! improves by less than `tolerance` (a minimum on the margin of C, where the undamped step
//! points outside: the cut-back steps only shrink from there), or when no damped step
//! improves (all: converged); or at `max_iterations` (not converged, reported).
//! λ = Σε²/(N − dim ϑ); cov θ = λ (J_rᵀJ_r)⁻¹ (θ block) at the optimum; V = Σε²/N.
//!
//! **Cost.** The columns of J_r within one polynomial are shifts of each other up to a
//! multiple of the impulse response h of 1/C ([`Family`]): each is built in O(N) from its
//! neighbour, and J_rᵀJ_r follows from the first row and column of each block by an O(1)
//! update per entry, so an iteration costs O(N·(dim + nc)) plus the dim³ solve instead of
//! O(N·dim²) (`super::structured`). The x columns start with a multiple of h, so their
//! products come from the D sums without a pass over the data; the gradient J_rᵀε is
//! (J_rᵀJ_r) κ + J_rᵀv with v = (1/C) y(n₀ + t) the a family's lead column (ε is a
//! combination of J_r's columns and v; see [`Problem::normal`]). The Hannan–Rissanen
//! regressions use the same structure (h = δ).

use nalgebra::{Cholesky, DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::IdentError;
use super::arx::{arx_ls_opt, arx_n0, check_samples, lstsq_fast, with_statistics};
use super::data::{self, FitOptions, MAX_DELAY, MAX_ORDER};
use super::model::{EstimationInfo, Model, Structure};
use super::structured::{
    Columns, Family, axpy_many, dot, filter_inv_c, free_responses, prior_states, shifted_lstsq,
};
use crate::experiment::Dataset;
use crate::poly::Poly;
use crate::poly::roots::{reflect_outside, within_radius};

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
        let mut th0 = prob.start()?;
        prob.optimal_states(&mut th0);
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
        let cov = sol.cov_unscaled * lambda;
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

/// Radius a root of C is kept inside (and a reflected root is capped at), so that a root
/// exactly on the unit circle moves inside.
const MAX_REFLECTED_RADIUS: f64 = 0.999;

/// Accepted steps in a row that improve by less than the tolerance before the optimiser
/// stops (one is enough when the step was cut back at the stability margin of C).
const STALL_STEPS: usize = 3;

/// Smallest Marquardt damping (relative to diag H): the "undamped" Gauss–Newton step.
const MU_MIN: f64 = 1e-12;

/// The optimiser's outcome.
struct Solution {
    theta: Vec<f64>,
    loss: f64,
    /// The θ block of (J_rᵀJ_r)⁻¹ (initial states marginalised out).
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

    /// Equation error w(t) = A y − B u, t = n₀…L−1 (one axpy per coefficient).
    fn w(&self, th: &[f64]) -> Vec<f64> {
        let (na, nb, n0, nk) = (self.na, self.nb, self.n0, self.nk);
        let mut w = self.y[n0..].to_vec();
        let mut terms: Vec<(f64, &[f64])> = Vec::with_capacity(na + nb);
        for (i, ai) in th[..na].iter().enumerate() {
            terms.push((*ai, &self.y[n0 - 1 - i..]));
        }
        for (j, bj) in th[na..na + nb].iter().enumerate() {
            terms.push((*bj, &self.neg_u[n0 - nk - j..]));
        }
        axpy_many(&mut w, &terms);
        w
    }

    /// Prediction errors for ϑ: ε = w/C from the initial states x.
    fn eps(&self, th: &[f64]) -> Vec<f64> {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        let c = &th[na + nb..na + nb + nc];
        let x = &th[na + nb + nc..];
        let w = self.w(th);
        let mut e = vec![0.0; w.len()];
        filter_inv_c(c, &mut e, &w, x);
        e
    }

    /// The top N rows of J_r = ∂[ε; x]/∂ϑ (module header) as dim columns of length N, built
    /// with the shift recursion of [`Family`]: one 1/C filter per polynomial plus the impulse
    /// response h, O(N·(dim + nc)) instead of O(N·dim·nc).
    ///
    /// a: col_i(t) = (1/C) y(n₀−1−i+t) (zero state at t = 0), α_i = y(n₀−2−i);
    /// b: col_j(t) = (1/C)(−u)(n₀−nk−j+t), α_j = −u(n₀−nk−j−1);
    /// c: col_k(t) = (1/C) ext(nc−k+t) with ext = [−x_nc … −x₁, −ε], α = ext(nc−k−1);
    /// x: the free responses g_m (unit pre-sample state ε(−m−1) = 1) satisfy
    /// g_{m−1}(t) = g_m(t−1) − c_m h(t) with g_{nc−1} = −c_nc h, so they form a family in the
    /// order m = nc−1 … 0.
    fn columns(&self, th: &[f64], e: &[f64], mut buf: Vec<f64>) -> Columns {
        let (na, nb, nc, n0, nk) = (self.na, self.nb, self.nc, self.n0, self.nk);
        let n = self.n();
        let dim = self.dim();
        let c = &th[na + nb..na + nb + nc];
        let x = &th[na + nb + nc..];
        let mut h = vec![0.0; n];
        // h(t) = δ(t) − Σ c_k h(t−k), the impulse response of 1/C.
        let mut imp = vec![0.0; n];
        imp[0] = 1.0;
        // Column `dim` is the lead column v = (1/C) y(n₀ + t) ahead of the a family (see
        // [`Problem::normal`]). Every entry is overwritten below, so a recycled buffer of the
        // right size is used as it is.
        if buf.len() != n * (dim + 1) {
            buf.clear();
            buf.resize(n * (dim + 1), 0.0);
        }
        let mut fams = Vec::with_capacity(4);
        // ext[nc + s] = −ε(s), ext[nc − m] = −x_m.
        let mut ext = vec![0.0; nc + n];
        for m in 1..=nc {
            ext[nc - m] = -x[m - 1];
        }
        for (d, v) in ext[nc..].iter_mut().zip(e) {
            *d = -v;
        }
        {
            // The first column of each polynomial's family, and h: one 1/C filter each.
            let s0 = n0 - nk;
            let mut heads: Vec<(usize, &[f64])> = Vec::with_capacity(3);
            heads.push((dim, &self.y[n0..n0 + n]));
            heads.push((na, &self.neg_u[s0..s0 + n]));
            if nc > 0 {
                heads.push((na + nb, &ext[nc - 1..nc - 1 + n]));
            }
            let mut chunks: Vec<Option<&mut [f64]>> = buf.chunks_exact_mut(n).map(Some).collect();
            let mut outs: Vec<&mut [f64]> = vec![&mut h];
            let mut srcs: Vec<&[f64]> = vec![&imp];
            for (j, src) in heads {
                if let Some(col) = chunks.get_mut(j).and_then(Option::take) {
                    outs.push(col);
                    srcs.push(src);
                }
            }
            for (o, s) in outs.iter_mut().zip(&srcs) {
                filter_inv_c(c, o, s, &[]);
            }
        }
        {
            // The lead column, then a₀…a_{na−1}: α = y(n₀−1), y(n₀−2), ….
            let cols: Vec<usize> = std::iter::once(dim).chain(0..na).collect();
            let alpha: Vec<f64> = (0..na).map(|i| self.y[n0 - 1 - i]).collect();
            fams.push(Family {
                cols,
                alpha,
                head: None,
            });
        }
        {
            let cols: Vec<usize> = (na..na + nb).collect();
            let alpha: Vec<f64> = (0..nb - 1).map(|j| self.neg_u[n0 - nk - j - 1]).collect();
            fams.push(Family {
                cols,
                alpha,
                head: None,
            });
        }
        if nc > 0 {
            let cols: Vec<usize> = (na + nb..na + nb + nc).collect();
            let alpha: Vec<f64> = (0..nc - 1).map(|i| ext[nc - 2 - i]).collect();
            fams.push(Family {
                cols,
                alpha,
                head: None,
            });
            // x: X_i = g_{nc−1−i}, ϑ column na+nb+nc+(nc−1−i); X_0 = −c_nc h, α_i = −c_{nc−1−i}.
            let base = na + nb + nc;
            let cols: Vec<usize> = (0..nc).map(|i| base + nc - 1 - i).collect();
            let alpha: Vec<f64> = (0..nc - 1).map(|i| -c[nc - 2 - i]).collect();
            let cn = c[nc - 1];
            let col0 = cols[0];
            for (d, hv) in buf[col0 * n..(col0 + 1) * n].iter_mut().zip(&h) {
                *d = -cn * hv;
            }
            fams.push(Family {
                cols,
                alpha,
                head: Some(-cn),
            });
        }
        for f in &fams {
            for (i, a) in f.alpha.iter().enumerate() {
                let (src, dst) = (f.cols[i], f.cols[i + 1]);
                // dst(t) = src(t−1) + α h(t), src(−1) = 0.
                let (s, d) = if src < dst {
                    let (lo, hi) = buf.split_at_mut(dst * n);
                    (&lo[src * n..(src + 1) * n], &mut hi[..n])
                } else {
                    let (lo, hi) = buf.split_at_mut(src * n);
                    (&hi[..n], &mut lo[dst * n..(dst + 1) * n])
                };
                d[0] = *a;
                for t in 1..n {
                    d[t] = s[t - 1] + a * h[t];
                }
            }
        }
        Columns { n, buf, h, fams }
    }

    /// The normal equations of the conditional problem at ϑ: J_rᵀJ_r (with the identity of
    /// the x prior rows) and J_rᵀr, r = [ε; x], plus the columns they came from.
    ///
    /// J_rᵀε needs no pass over the data: ε = (1/C)(A y − B u) + G x is a combination of the
    /// Jacobian's own columns, ε = v + Σ aᵢ J_{aᵢ} + Σ bⱼ J_{bⱼ} + Σ x_m J_{x_m} with the lead
    /// column v = (1/C) y(n₀ + t), so J_rᵀε = (J_rᵀJ_r) κ + J_rᵀv (κ = ϑ with the c entries
    /// zeroed), and J_rᵀv is the extra row of the Gram matrix with v as the a family's first
    /// column.
    fn normal(&self, th: &[f64], e: &[f64], spare: Vec<f64>) -> Normal {
        let cols = self.columns(th, e, spare);
        let dim = self.dim();
        let g = cols.gram(dim + 1);
        let mut jtj = g.view((0, 0), (dim, dim)).into_owned();
        let x0 = self.na + self.nb + self.nc;
        let x = &th[x0..];
        let mut kappa = DVector::from_column_slice(th);
        for k in self.na + self.nb..x0 {
            kappa[k] = 0.0;
        }
        let mut jtr = &jtj * kappa + g.view((0, dim), (dim, 1));
        for (m, xm) in x.iter().enumerate() {
            jtj[(x0 + m, x0 + m)] += 1.0;
            jtr[x0 + m] += xm;
        }
        Normal { jtj, jtr, cols }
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
        let h0 = arx_n0(nh, nh, nk);
        let long_resid = match shifted_lstsq(
            &[(self.y, h0 - 1, nh, -1.0), (self.u, h0 - nk, nh, 1.0)],
            &self.y[h0..],
        ) {
            Some((_, r)) => r,
            None => match arx_ls_opt(self.u, self.y, nh, nh, nk, false) {
                Ok(long) => long.resid.as_slice().to_vec(),
                Err(_) => {
                    plain(&mut th)?;
                    return Ok(th);
                }
            },
        };
        let mut ehat = vec![0.0; len];
        ehat[h0..].copy_from_slice(&long_resid);
        let s0 = (h0 + nc).max(self.n0);
        if len <= s0 + 2 * (na + nb + nc) {
            plain(&mut th)?;
            return Ok(th);
        }
        let rows = len - s0;
        let p = na + nb + nc;
        let mut fams = vec![(self.u, s0 - nk, nb, 1.0), (&ehat[..], s0 - 1, nc, 1.0)];
        if na > 0 {
            fams.insert(0, (self.y, s0 - 1, na, -1.0));
        }
        if let Some((theta, _)) = shifted_lstsq(&fams, &self.y[s0..]) {
            th[..p].copy_from_slice(&theta);
            self.stabilise(&mut th)?;
            return Ok(th);
        }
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

    /// Set the initial states x of ϑ to their optimum for the current (A, B, C): ε is affine
    /// in x, ε = ε₀ + G x, so x = −(GᵀG + I)⁻¹ Gᵀε₀ minimises Σε² + Σx².
    fn optimal_states(&self, th: &mut [f64]) {
        let nc = self.nc;
        if nc == 0 {
            return;
        }
        let x0 = self.na + self.nb + nc;
        th[x0..].iter_mut().for_each(|v| *v = 0.0);
        let e0 = self.eps(th);
        if let Some((x, _)) = prior_states(&th[self.na + self.nb..x0], &e0) {
            th[x0..].copy_from_slice(&x);
        }
    }

    /// Quadratic line search along an accepted step δ = cand − th: with φ(α) the objective at
    /// th + αδ, φ(0), φ'(0) = 2gᵀδ and φ(1) give the parabola's minimiser α*; when it lies in
    /// (0.05, 0.95) (the step overshot: the gain ratio was low) and φ(α*) < φ(1), that point
    /// is returned instead.
    fn line_search(
        &self,
        th: &[f64],
        cand: &[f64],
        g: &DVector<f64>,
        ev: &Eval,
        ec: &Eval,
    ) -> Result<Option<(Vec<f64>, Eval)>, IdentError> {
        let step: Vec<f64> = cand.iter().zip(th).map(|(c, t)| c - t).collect();
        let slope = 2.0 * step.iter().zip(g.iter()).map(|(a, b)| a * b).sum::<f64>();
        let curv = ec.obj - ev.obj - slope;
        if !(slope < 0.0 && curv > 0.0) {
            return Ok(None);
        }
        let alpha = -slope / (2.0 * curv);
        if !(alpha > 0.05 && alpha < 0.95) {
            return Ok(None);
        }
        let mut c2: Vec<f64> = th.iter().zip(&step).map(|(t, d)| t + alpha * d).collect();
        let _ = self.keep_inside(th, &mut c2);
        self.stabilise(&mut c2)?;
        Ok(self
            .evaluate(&c2)
            .filter(|e2| e2.obj < ec.obj)
            .map(|e2| (c2, e2)))
    }

    /// Shorten the step from `th` to `cand` (halving, at most 20 times) until C of `cand`
    /// has all roots inside the reflection radius; `th` itself is inside. True when the step
    /// was shortened.
    fn keep_inside(&self, th: &[f64], cand: &mut [f64]) -> bool {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        if nc == 0 {
            return false;
        }
        let inside =
            |v: &[f64]| within_radius(&c_poly(&v[na + nb..na + nb + nc]), MAX_REFLECTED_RADIUS);
        if inside(cand) || !inside(th) {
            return false;
        }
        for _ in 0..20 {
            for (cv, tv) in cand.iter_mut().zip(th) {
                *cv = tv + 0.5 * (*cv - tv);
            }
            if inside(cand) {
                return true;
            }
        }
        true
    }

    /// Reflect unstable C roots of ϑ in place.
    fn stabilise(&self, th: &mut [f64]) -> Result<(), IdentError> {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        if nc == 0 {
            return Ok(());
        }
        let c = c_poly(&th[na + nb..na + nb + nc]);
        if !within_radius(&c, MAX_REFLECTED_RADIUS * (1.0 + 1e-9)) {
            let r = reflect_outside(&c, MAX_REFLECTED_RADIUS)?.to_q_inv(nc);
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
            let mut m = free_responses(c, eps.len()).gram(nc);
            for i in 0..nc {
                m[(i, i)] += 1.0;
            }
            let ch = Cholesky::new(m)?;
            lndet = 2.0 * ch.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
        }
        let f = (lndet / (2.0 * eps.len() as f64)).exp();
        let obj = f * f * s;
        obj.is_finite().then_some(Eval { eps, f, obj })
    }

    /// The LM system at ϑ: H̃ = J̃ᵀJ̃ and g̃ = J̃ᵀr̃ of the residuals r̃ = f·[ε; x] with
    /// J̃ = f (J_r + r dᵀ), formed from the conditional normal equations without building J̃:
    /// H̃ = f² (JᵀJ + v dᵀ + d vᵀ + s d dᵀ), g̃ = f² (v + s d), v = J_rᵀr, s = rᵀr (in the
    /// conditional case H̃ = J_rᵀJ_r, g̃ = v).
    fn system(&self, th: &[f64], ev: &Eval, spare: Vec<f64>) -> Sys {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        let n = ev.eps.len();
        let nm = self.normal(th, &ev.eps, spare);
        if !(self.exact && nc > 0) {
            return Sys {
                h: nm.jtj.clone(),
                g: nm.jtr,
                jtj: nm.jtj,
                spare: nm.cols.buf,
            };
        }
        let mut d = DVector::<f64>::zeros(self.dim());
        {
            // d ln det(I + GᵀG)/d c_k = 2 tr(M⁻¹ Gᵀ ∂G/∂c_k); G = the x columns of J_ε.
            let c = &th[na + nb..na + nb + nc];
            let g: Vec<&[f64]> = (0..nc).map(|m| nm.cols.col(na + nb + nc + m)).collect();
            let mm = DMatrix::from_fn(nc, nc, |i, k| dot(g[i], g[k]) + f64::from(i == k));
            if let Some(minv) = Cholesky::new(mm).map(|ch| ch.inverse()) {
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
                    d[na + nb + k - 1] = 2.0 * tr / (2.0 * n as f64);
                }
            }
        }
        let s = sumsq(&ev.eps) + sumsq(&th[na + nb + nc..]);
        let v = &nm.jtr;
        let f2 = ev.f * ev.f;
        let vd = v * d.transpose();
        let h = (&nm.jtj + &vd + vd.transpose() + (&d * d.transpose()) * s) * f2;
        let g = (v + &d * s) * f2;
        Sys {
            h,
            g,
            jtj: nm.jtj,
            spare: nm.cols.buf,
        }
    }

    /// Levenberg–Marquardt from ϑ₀ on the exact-likelihood least-squares form.
    fn lm(&self, mut th: Vec<f64>, max_iter: usize, tol: f64) -> Result<Solution, IdentError> {
        let dim = self.dim();
        let mut ev = self
            .evaluate(&th)
            .ok_or(IdentError::Numerical("ARMAX start value"))?;
        let mut mu: f64 = 1e-3;
        let mut converged = false;
        let mut iterations = 0;
        let mut stalled = 0;
        let mut sys = self.system(&th, &ev, Vec::new());
        let mut current = true;
        for it in 0..max_iter {
            iterations = it + 1;
            let (h, g) = (&sys.h, &sys.g);
            let dg: Vec<f64> = (0..dim).map(|i| h[(i, i)]).collect();
            let dmax = dg.iter().fold(0.0f64, |m, v| m.max(*v));
            let floor = 1e-14 * dmax.max(f64::MIN_POSITIVE);
            // Expected improvement of the (almost) undamped Gauss–Newton step, gᵀH⁻¹g. The
            // damped step at the current μ is solved first: its gᵀ(H + μD)⁻¹g is a lower bound,
            // so when it already exceeds the tolerance the Gauss–Newton solve is skipped (the
            // same decision either way).
            let mu0 = mu.max(MU_MIN);
            let mut first = solve_damped(h, g, &dg, mu0, floor);
            let bound_met = first.as_ref().is_some_and(|d| -d.dot(g) > tol * ev.obj);
            if !bound_met {
                let gn = if mu0 <= MU_MIN {
                    first.clone()
                } else {
                    solve_damped(h, g, &dg, MU_MIN, floor)
                };
                if gn.is_some_and(|d| -d.dot(g) <= tol * ev.obj) {
                    converged = true;
                    break;
                }
            }
            let mut accepted = false;
            while mu < 1e12 {
                let step = match first.take() {
                    Some(d) => Some(d),
                    None if mu <= mu0 => None,
                    None => solve_damped(h, g, &dg, mu, floor),
                };
                if let Some(delta) = step {
                    let mut cand: Vec<f64> =
                        th.iter().zip(delta.iter()).map(|(a, d)| a + d).collect();
                    let walled = self.keep_inside(&th, &mut cand);
                    self.stabilise(&mut cand)?;
                    if let Some(mut ec) = self.evaluate(&cand).filter(|ec| ec.obj < ev.obj) {
                        if let Some((c2, e2)) = self.line_search(&th, &cand, g, &ev, &ec)? {
                            cand = c2;
                            ec = e2;
                        }
                        if ev.obj - ec.obj <= tol * ev.obj {
                            stalled += 1;
                            if walled {
                                // Cut back to stay inside the stability margin and still
                                // below `tol`: the minimum is on the margin.
                                stalled = STALL_STEPS;
                            }
                        } else {
                            stalled = 0;
                        }
                        th = cand;
                        ev = ec;
                        current = false;
                        mu = (mu * 0.1).max(MU_MIN);
                        accepted = true;
                        break;
                    }
                }
                mu *= 10.0;
            }
            if !accepted || stalled >= STALL_STEPS {
                // No damped step lowers the objective, or three steps in a row lowered it by
                // less than `tol` (relative): a (possibly constrained) minimum.
                converged = true;
                break;
            }
            sys = self.system(&th, &ev, std::mem::take(&mut sys.spare));
            current = true;
        }
        // cov from the unscaled J_rᵀJ_r at the final ϑ.
        let jtj = if current {
            sys.jtj
        } else {
            self.normal(&th, &ev.eps, std::mem::take(&mut sys.spare))
                .jtj
        };
        let cov_unscaled = theta_block_inverse(&jtj, self.na + self.nb + self.nc)?;
        Ok(Solution {
            loss: sumsq(&ev.eps),
            theta: th,
            cov_unscaled,
            iterations,
            converged,
        })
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

/// The LM system at one ϑ (see [`Problem::system`]).
struct Sys {
    /// H̃ = J̃ᵀJ̃.
    h: DMatrix<f64>,
    /// g̃ = J̃ᵀr̃.
    g: DVector<f64>,
    /// The unscaled J_rᵀJ_r (the covariance's information matrix).
    jtj: DMatrix<f64>,
    /// The storage of the Jacobian columns, recycled by the next system.
    spare: Vec<f64>,
}

/// Conditional normal equations at one ϑ.
struct Normal {
    jtj: DMatrix<f64>,
    jtr: DVector<f64>,
    cols: Columns,
}

/// z^nc·C(z⁻¹) for C = 1 + c₁q⁻¹ + … + c_nc q⁻ⁿᶜ (`c` = [c₁ … c_nc]).
fn c_poly(c: &[f64]) -> Poly {
    let mut desc = Vec::with_capacity(c.len() + 1);
    desc.push(1.0);
    desc.extend_from_slice(c);
    Poly::from_descending(&desc)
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

/// The leading d × d block of H⁻¹ for H = [[H_θθ, H_θx], [H_xθ, H_xx]]: the inverse of the
/// Schur complement S = H_θθ − H_θx H_xx⁻¹ H_xθ (H_xx = GᵀG + I is positive definite), so
/// only a d × d matrix is inverted; the full inverse if H_xx fails to factor.
fn theta_block_inverse(h: &DMatrix<f64>, d: usize) -> Result<DMatrix<f64>, IdentError> {
    let p = h.ncols();
    if d == p {
        return inverse_normal(h);
    }
    let hxx = h.view((d, d), (p - d, p - d)).into_owned();
    let Some(ch) = Cholesky::new(hxx) else {
        return Ok(inverse_normal(h)?.view((0, 0), (d, d)).into_owned());
    };
    // W = L⁻¹ H_xθ, S = H_θθ − WᵀW.
    let mut w = h.view((d, 0), (p - d, d)).into_owned();
    ch.l_dirty().solve_lower_triangular_mut(&mut w);
    let mut s = h.view((0, 0), (d, d)).into_owned();
    s -= w.tr_mul(&w);
    // Symmetric by construction up to rounding; make it exact.
    for i in 0..d {
        for k in 0..i {
            let v = 0.5 * (s[(i, k)] + s[(k, i)]);
            s[(i, k)] = v;
            s[(k, i)] = v;
        }
    }
    inverse_normal(&s)
}

/// H⁻¹ = (JᵀJ)⁻¹ through the column-scaled Cholesky factor, or the SVD pseudo-inverse when the
/// information matrix is singular (over-parameterised orders with cancelling roots).
fn inverse_normal(h: &DMatrix<f64>) -> Result<DMatrix<f64>, IdentError> {
    let p = h.ncols();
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

    impl Problem<'_> {
        /// J_r = ∂[ε; x]/∂ϑ ((N + nc) × dim), each column filtered on its own (the reference for
        /// the shift recursion of [`Problem::columns`]): the top N rows
        /// are the regressors filtered by 1/C, the bottom nc rows the identity of the x prior.
        fn dense_jacobian(&self, th: &[f64], e: &[f64]) -> DMatrix<f64> {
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
    }

    /// The PEM problem of orders (na, nb, nc, nk) on (u, y), −u given.
    fn problem<'a>(
        u: &'a [f64],
        y: &'a [f64],
        neg_u: &'a [f64],
        (na, nb, nc, nk): (usize, usize, usize, usize),
        exact: bool,
    ) -> Problem<'a> {
        Problem {
            u,
            y,
            na,
            nb,
            nc,
            nk,
            n0: arx_n0(na, nb, nk),
            exact,
            neg_u,
        }
    }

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
    fn shift_recursion_gram_matches_the_dense_jacobian() {
        let (u, y) = problem_data();
        let neg_u: Vec<f64> = u.iter().map(|v| -v).collect();
        for (na, nb, nc, nk) in [
            (2, 2, 1, 1),
            (0, 3, 2, 0),
            (3, 1, 3, 2),
            (10, 10, 10, 0),
            (1, 4, 0, 3),
        ] {
            let p = problem(&u, &y, &neg_u, (na, nb, nc, nk), false);
            let mut th = p.start().unwrap();
            for (i, v) in th.iter_mut().enumerate() {
                *v += 0.02 * ((i * 7 % 5) as f64 - 2.0);
            }
            p.stabilise(&mut th).unwrap();
            let eps = p.eps(&th);
            let dense = p.dense_jacobian(&th, &eps);
            let nm = p.normal(&th, &eps, Vec::new());
            let n = eps.len();
            for j in 0..p.dim() {
                let scale = dense.column(j).amax().max(1e-300);
                for t in 0..n {
                    assert!(
                        (nm.cols.col(j)[t] - dense[(t, j)]).abs() <= 1e-11 * scale,
                        "({na},{nb},{nc},{nk}) column {j} row {t}"
                    );
                }
            }
            let want = dense.tr_mul(&dense);
            let r = DVector::from_iterator(
                n + nc,
                eps.iter().chain(th[na + nb + nc..].iter()).copied(),
            );
            let want_g = dense.tr_mul(&r);
            for i in 0..p.dim() {
                for k in 0..p.dim() {
                    let s = (want[(i, i)] * want[(k, k)]).sqrt();
                    assert!(
                        (nm.jtj[(i, k)] - want[(i, k)]).abs() <= 1e-10 * s,
                        "({na},{nb},{nc},{nk}) JᵀJ[{i},{k}] {} vs {}",
                        nm.jtj[(i, k)],
                        want[(i, k)]
                    );
                }
                assert!((nm.jtr[i] - want_g[i]).abs() <= 1e-10 * want_g.norm());
            }
        }
    }

    #[test]
    fn free_responses_by_shifts_match_the_direct_recursion_and_gram() {
        // C = (1 − 1.9 cos 0.7 q⁻¹ + 0.9025 q⁻²)(1 + 0.9 q⁻¹)(1 − 0.3 q⁻¹): roots 0.95 e^{±0.7i},
        // −0.9, 0.3 (slow decay, alternating signs).
        let c = [-0.853_200_16, -0.239_420_09, 0.933_864_04, -0.243_675];
        let n = 200;
        let g = free_responses(&c, n);
        let mut gm = DMatrix::<f64>::zeros(n, c.len());
        for m in 0..c.len() {
            // ε(t) = −Σ c_k ε(t−k) from the unit pre-sample state ε(−m−1) = 1.
            let mut e = vec![0.0; n];
            for t in 0..n {
                let mut v = 0.0;
                for (k, ck) in c.iter().enumerate() {
                    let lag = k + 1;
                    let prev = if t >= lag {
                        e[t - lag]
                    } else {
                        f64::from(lag - t - 1 == m)
                    };
                    v -= ck * prev;
                }
                e[t] = v;
            }
            for t in 0..n {
                assert!((g.col(m)[t] - e[t]).abs() <= 1e-13, "g_{m}({t})");
                gm[(t, m)] = e[t];
            }
        }
        let want = gm.tr_mul(&gm);
        let got = g.gram(c.len());
        assert!((got - &want).amax() <= 1e-12 * want.amax());
    }

    #[test]
    fn theta_block_of_the_inverse_by_schur_complement_matches_the_full_inverse() {
        let (u, y) = problem_data();
        let neg_u: Vec<f64> = u.iter().map(|v| -v).collect();
        let p = problem(&u, &y, &neg_u, (3, 3, 3, 1), false);
        let mut th = p.start().unwrap();
        p.optimal_states(&mut th);
        let h = p.normal(&th, &p.eps(&th), Vec::new()).jtj;
        let full = inverse_normal(&h).unwrap();
        let d = 9;
        let block = theta_block_inverse(&h, d).unwrap();
        let want = full.view((0, 0), (d, d)).into_owned();
        assert!((block - &want).amax() <= 1e-9 * want.amax());
    }

    #[test]
    fn shifted_least_squares_matches_the_dense_solution() {
        let (u, y) = problem_data();
        let (na, nb, nk) = (4, 3, 1);
        let n0 = arx_n0(na, nb, nk);
        let (theta, resid) =
            shifted_lstsq(&[(&y, n0 - 1, na, -1.0), (&u, n0 - nk, nb, 1.0)], &y[n0..]).unwrap();
        let dense = arx_ls_opt(&u, &y, na, nb, nk, false).unwrap();
        for (a, b) in theta.iter().zip(dense.theta.iter()) {
            assert!((a - b).abs() < 1e-10 * (1.0 + b.abs()), "{a} vs {b}");
        }
        for (a, b) in resid.iter().zip(dense.resid.iter()) {
            assert!((a - b).abs() < 1e-10);
        }
        // The same regression with the y family second: rhs is then not the first family's
        // lead column, and Φᵀrhs comes from dot products.
        let (theta2, _) =
            shifted_lstsq(&[(&u, n0 - nk, nb, 1.0), (&y, n0 - 1, na, -1.0)], &y[n0..]).unwrap();
        let swapped = theta2[nb..].iter().chain(&theta2[..nb]);
        for (a, b) in swapped.zip(dense.theta.iter()) {
            assert!((a - b).abs() < 1e-10 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }

    #[test]
    fn analytic_gradient_matches_finite_differences() {
        let (u, y) = problem_data();
        let neg_u: Vec<f64> = u.iter().map(|v| -v).collect();
        for (na, nb, nc) in [(2, 2, 1), (2, 2, 2), (3, 3, 3)] {
            let p = problem(&u, &y, &neg_u, (na, nb, nc, 1), true);
            let mut th = p.start().unwrap();
            for (i, v) in th.iter_mut().enumerate() {
                *v += 0.01 * ((i * 7 % 5) as f64 - 2.0);
            }
            p.stabilise(&mut th).unwrap();
            let ev = p.evaluate(&th).unwrap();
            let g = p.system(&th, &ev, Vec::new()).g * 2.0;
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
