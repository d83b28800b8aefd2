//! ARMAX(na, nb, nc, nk) by the prediction-error method: the model spec and its entry points.
//!
//! A(q⁻¹) y(t) = B(q⁻¹) q⁻ⁿᵏ u(t) + C(q⁻¹) e(t) (docs/architecture.md §3.5), `ts` in s, `u` in
//! actuation units, `y` = ΔR in cm; orders as MATLAB `armax(data, [na nb nc nk])`. The estimate
//! minimises the exact Gaussian likelihood of the prediction errors ε = (A y − B q⁻ⁿᵏ u)/C
//! over ϑ = [a₁…a_na, b₀…b_{nb−1}, c₁…c_nc, x₁…x_nc] (x: the nc pre-sample innovations), and
//! [`ArmaxSpec::fit_with`] turns it into a [`Model`] with λ = Σε²/(N − dim ϑ) (cm²),
//! cov θ = λ (J_rᵀJ_r)⁻¹ (θ block) and V = Σε²/N. The pieces, in the shape of a
//! problem/solver library:
//!
//! * [`problem`] — the prediction-error problem: ε, the objective N ln S + ln det(I + GᵀG)
//!   as a sum of squares, the analytic Jacobian from the shift structure, the stability
//!   margin of C;
//! * [`start`] — the start value (long ARX, Hannan–Rissanen, optimal initial states);
//! * [`solver`] — Levenberg–Marquardt with a quadratic line search, its stopping rules and
//!   the covariance from the final information matrix.
//!
//! Why it is built this way:
//!
//! * The initial states x are estimated with θ (MATLAB's "estimate initial condition"): with a
//!   C root near −1 the 1/C transient would otherwise bias c and inflate the loss.
//! * The x are the pre-sample innovations e(n₀−k) ~ N(0, λ), so the exact likelihood
//!   (conditional on the first n₀ outputs) carries ln det(I + GᵀG); without it ĉ is biased
//!   towards the unit circle (by ≈ 0.2 CRB on the reference design), with it the estimator
//!   reaches the bound. Written as one sum of squares, as in Ansley's method.
//! * C is kept inside |z| < 0.999 and reflected roots are capped there: without the cap,
//!   over-fitted orders spend most iterations creeping a C root towards the unit circle.
//! * The quadratic line search: the objective of over-parameterised orders is far from
//!   quadratic (Gauss–Newton gain ratio ≈ 0.25 there).
//! * Cost: O(N·(dim + nc)) per iteration plus the dim³ solve, not O(N·dim²), from the shift
//!   structure of the filtered regressors (`super::structured`).

mod problem;
mod solver;
mod start;

use serde::{Deserialize, Serialize};

use super::IdentError;
use super::arx::{arx_n0, check_samples, with_statistics};
use super::data::{self, FitOptions, MAX_DELAY, MAX_ORDER};
use super::model::{EstimationInfo, Model, Structure};
use crate::experiment::Dataset;
use problem::Problem;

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

#[cfg(test)]
mod fixtures {
    //! The PEM problems the unit tests of [`super::problem`], [`super::start`] and
    //! [`super::solver`] share: a second-order ARMAX on 300 samples (u = ±1, e uniform).

    use super::super::arx::arx_n0;
    use super::problem::Problem;

    /// The PEM problem of orders (na, nb, nc, nk) on (u, y), −u given.
    pub(super) fn problem<'a>(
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

    pub(super) fn problem_data() -> (Vec<f64>, Vec<f64>) {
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
}
