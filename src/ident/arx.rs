//! ARX(na, nb, nk) by linear least squares, solved by Householder QR (never the normal
//! equations).
//!
//! A(q⁻¹) y(t) = B(q⁻¹) q⁻ⁿᵏ u(t) + e(t) is the linear regression y(t) = φ(t)ᵀθ + e(t) with
//! φ(t) = [−y(t−1) … −y(t−na), u(t−nk) … u(t−nk−nb+1)] and θ = [a₁…a_na, b₀…b_{nb−1}].
//! Rows t = n₀ … L−1 of the window are used, n₀ = max(na, nk+nb−1), so no regressor reaches
//! before the window: N = L − n₀ prediction errors. The columns of Φ are scaled to unit norm
//! before the QR (rank is judged on the scaled R: |r_ii| < 1e-10 is rank deficient).
//! λ = Σε²/(N − d), cov θ = λ (ΦᵀΦ)⁻¹ = λ S⁻¹R⁻¹R⁻ᵀS⁻¹, d = na + nb; loss V = Σε²/N.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::IdentError;
use super::data::{self, FitOptions, MAX_DELAY, MAX_ORDER};
use super::model::{EstimationInfo, Model, ModelStd, Structure};
use crate::experiment::Dataset;

/// Relative threshold on the diagonal of the column-scaled R below which a regression is
/// rank deficient.
pub(crate) const RANK_TOL: f64 = 1e-10;

/// An ARX model structure A y = B q⁻ⁿᵏ u + e to estimate by least squares.
///
/// ```
/// use softpid::experiment::Dataset;
/// use softpid::ident::ArxSpec;
///
/// // Noise-free data from y(t) = 0.8 y(t-1) + 0.5 u(t-1), i.e. A = 1 - 0.8q⁻¹, B = 0.5, nk = 1.
/// let u: Vec<f64> = (0..200).map(|k| if (k * 7919) % 13 < 6 { 1.0 } else { -1.0 }).collect();
/// let mut y = vec![0.0; 200];
/// for t in 1..200 {
///     y[t] = 0.8 * y[t - 1] + 0.5 * u[t - 1];
/// }
/// let data = Dataset::new(0.01, u, y).unwrap();
/// let model = ArxSpec { na: 1, nb: 1, nk: 1 }.fit(&data).unwrap();
/// assert!((model.a[1] + 0.8).abs() < 1e-12);
/// assert!((model.b[0] - 0.5).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArxSpec {
    /// Order of A (0..=10).
    pub na: usize,
    /// Number of B coefficients (1..=10).
    pub nb: usize,
    /// Input delay in samples (0 = direct feedthrough).
    pub nk: usize,
}

impl ArxSpec {
    /// Estimate on the rows after the warm-up, raw data.
    pub fn fit(&self, ds: &Dataset) -> Result<Model, IdentError> {
        self.fit_with(ds, &FitOptions::default())
    }

    /// Estimate with explicit options (window, detrending).
    pub fn fit_with(&self, ds: &Dataset, opts: &FitOptions) -> Result<Model, IdentError> {
        let &Self { na, nb, nk } = self;
        data::check_order("na", na, 0, MAX_ORDER)?;
        data::check_order("nb", nb, 1, MAX_ORDER)?;
        data::check_order("nk", nk, 0, MAX_DELAY)?;
        let w = data::window(ds, opts.range.clone(), opts.detrend, None)?;
        check_samples(w.u.len(), arx_n0(na, nb, nk), na + nb)?;
        data::check_excitation(&w, nb)?;
        let fit = arx_ls(&w.u, &w.y, na, nb, nk)?;
        let n = fit.resid.len();
        let d = na + nb;
        let ssr = fit.resid.norm_squared();
        let lambda = ssr / (n - d) as f64;
        let info = EstimationInfo {
            method: "arx-qr".into(),
            start: w.start,
            end: w.end,
            n_errors: n,
            detrend: w.offsets,
            iterations: 0,
            converged: true,
        };
        let th = fit.theta.as_slice();
        let mut a = vec![1.0];
        a.extend_from_slice(&th[..na]);
        let b = th[na..].to_vec();
        with_statistics(
            Structure::Arx,
            ds.ts,
            nk,
            (a, b, vec![1.0]),
            &(fit.cov_unscaled * lambda),
            lambda,
            ssr / n as f64,
            info,
        )
    }
}

/// Rows consumed by the lags of an ARX regression.
pub(crate) fn arx_n0(na: usize, nb: usize, nk: usize) -> usize {
    na.max(nk + nb - 1)
}

/// Fail unless a window of `len` rows leaves more than `params` errors after `n0` lag rows.
pub(crate) fn check_samples(len: usize, n0: usize, params: usize) -> Result<(), IdentError> {
    if len <= n0 + 1 {
        return Err(IdentError::NotEnoughSamples {
            needed: n0 + params + 1,
            found: len,
        });
    }
    let n = len - n0;
    if params >= n {
        return Err(IdentError::TooManyParameters { params, samples: n });
    }
    Ok(())
}

/// A least-squares solution.
pub(crate) struct Lstsq {
    /// θ̂.
    pub theta: DVector<f64>,
    /// Residuals rhs − Φθ̂.
    pub resid: DVector<f64>,
    /// (ΦᵀΦ)⁻¹.
    pub cov_unscaled: DMatrix<f64>,
}

/// Solve min ‖Φθ − rhs‖ by QR with unit-norm column scaling. `Err(rank)` when rank deficient.
pub(crate) fn lstsq(phi: DMatrix<f64>, rhs: &DVector<f64>) -> Result<Lstsq, usize> {
    lstsq_opt(phi, rhs, true)
}

/// [`lstsq`], computing (ΦᵀΦ)⁻¹ only when `want_cov` (else it is left empty).
pub(crate) fn lstsq_opt(
    mut phi: DMatrix<f64>,
    rhs: &DVector<f64>,
    want_cov: bool,
) -> Result<Lstsq, usize> {
    let p = phi.ncols();
    let s: Vec<f64> = (0..p).map(|j| phi.column(j).norm()).collect();
    for (j, &sj) in s.iter().enumerate() {
        if sj > 0.0 {
            phi.column_mut(j).unscale_mut(sj);
        }
    }
    let qr = phi.clone().qr();
    let r = qr.r();
    let rank = (0..p)
        .filter(|&i| s[i] > 0.0 && r[(i, i)].abs() > RANK_TOL)
        .count();
    if rank < p {
        return Err(rank);
    }
    let mut qtb = rhs.clone();
    qr.q_tr_mul(&mut qtb);
    let top = qtb.rows(0, p).into_owned();
    let ts = r.solve_upper_triangular(&top).ok_or(rank)?;
    let resid = rhs - &phi * &ts;
    let theta = DVector::from_iterator(p, ts.iter().zip(&s).map(|(t, sj)| t / sj));
    if !want_cov {
        return Ok(Lstsq {
            theta,
            resid,
            cov_unscaled: DMatrix::zeros(0, 0),
        });
    }
    let rinv = r
        .solve_upper_triangular(&DMatrix::identity(p, p))
        .ok_or(rank)?;
    let mut cov = &rinv * rinv.transpose();
    for i in 0..p {
        for j in 0..p {
            cov[(i, j)] /= s[i] * s[j];
        }
    }
    Ok(Lstsq {
        theta,
        resid,
        cov_unscaled: cov,
    })
}

/// Least squares by the (column-scaled) normal equations and Cholesky: only for start values,
/// where speed matters more than the last digits; falls back to [`lstsq_opt`] when the Gram
/// matrix is not numerically positive definite.
pub(crate) fn lstsq_fast(phi: DMatrix<f64>, rhs: &DVector<f64>) -> Result<Lstsq, usize> {
    let p = phi.ncols();
    let g = phi.tr_mul(&phi);
    let s: Vec<f64> = (0..p).map(|i| g[(i, i)].sqrt()).collect();
    if s.iter().all(|v| *v > 0.0 && v.is_finite()) {
        let gs = DMatrix::from_fn(p, p, |i, k| g[(i, k)] / (s[i] * s[k]));
        // rcond ≳ 1e-10 on the scaled Gram matrix, else QR.
        let dmin = (0..p).map(|i| gs[(i, i)]).fold(f64::INFINITY, f64::min);
        if let Some(ch) = nalgebra::Cholesky::new(gs).filter(|_| dmin > 0.0) {
            let l = ch.l();
            let lmin = l
                .diagonal()
                .iter()
                .fold(f64::INFINITY, |a, v| a.min(v.abs()));
            if lmin > 1e-5 {
                let b = phi.tr_mul(rhs);
                let bs = DVector::from_fn(p, |i, _| b[i] / s[i]);
                let ts = ch.solve(&bs);
                let theta = DVector::from_fn(p, |i, _| ts[i] / s[i]);
                let resid = rhs - &phi * &theta;
                return Ok(Lstsq {
                    theta,
                    resid,
                    cov_unscaled: DMatrix::zeros(0, 0),
                });
            }
        }
    }
    lstsq_opt(phi, rhs, false)
}

/// ARX least squares on a window (see the module header).
pub(crate) fn arx_ls(
    u: &[f64],
    y: &[f64],
    na: usize,
    nb: usize,
    nk: usize,
) -> Result<Lstsq, IdentError> {
    arx_ls_opt(u, y, na, nb, nk, true)
}

/// [`arx_ls`] with the covariance optional; without it, solved by [`lstsq_fast`] (start
/// values only).
pub(crate) fn arx_ls_opt(
    u: &[f64],
    y: &[f64],
    na: usize,
    nb: usize,
    nk: usize,
    want_cov: bool,
) -> Result<Lstsq, IdentError> {
    let n0 = arx_n0(na, nb, nk);
    let len = y.len();
    check_samples(len, n0, na + nb)?;
    let n = len - n0;
    let phi = DMatrix::from_fn(n, na + nb, |r, j| {
        let t = r + n0;
        if j < na {
            -y[t - 1 - j]
        } else {
            u[t - nk - (j - na)]
        }
    });
    let rhs = DVector::from_column_slice(&y[n0..]);
    let sol = if want_cov {
        lstsq_opt(phi, &rhs, true)
    } else {
        lstsq_fast(phi, &rhs)
    };
    sol.map_err(|rank| IdentError::RankDeficient {
        na,
        nb,
        nk,
        rank,
        params: na + nb,
    })
}

/// Build a model and attach covariance, standard deviations, λ, loss and estimation info,
/// refusing anything non-finite.
#[allow(clippy::too_many_arguments)]
pub(crate) fn with_statistics(
    structure: Structure,
    ts: f64,
    nk: usize,
    (a, b, c): (Vec<f64>, Vec<f64>, Vec<f64>),
    cov: &DMatrix<f64>,
    lambda: f64,
    loss: f64,
    info: EstimationInfo,
) -> Result<Model, IdentError> {
    let mut m = Model::from_polynomials(structure, ts, nk, a, b, c)?;
    let d = m.n_params();
    if cov.nrows() != d || cov.ncols() != d || cov.iter().any(|v| !v.is_finite()) {
        return Err(IdentError::Numerical("parameter covariance"));
    }
    if !(lambda.is_finite() && loss.is_finite()) {
        return Err(IdentError::Numerical("noise variance"));
    }
    let sd: Vec<f64> = (0..d).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let (na, nb) = (m.na(), m.nb());
    let mut sa = vec![0.0];
    sa.extend_from_slice(&sd[..na]);
    let mut sc = vec![0.0];
    sc.extend_from_slice(&sd[na + nb..]);
    m.std = Some(ModelStd {
        a: sa,
        b: sd[na..na + nb].to_vec(),
        c: sc,
    });
    m.covariance = (0..d)
        .map(|i| (0..d).map(|j| cov[(i, j)]).collect())
        .collect();
    m.noise_variance = lambda;
    m.loss = Some(loss);
    m.estimation = Some(info);
    m.validate()?;
    Ok(m)
}
