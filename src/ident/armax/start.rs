//! The ARMAX start value ϑ₀: a long ARX, then Hannan–Rissanen, then the optimal initial states.
//!
//! 1. A high-order ARX (orders nh = max(na, nb) + nc + 3, lowered until the regression has at
//!    least 4 rows per parameter) by least squares gives residuals ê(t) (cm), estimates of
//!    the innovations e(t).
//! 2. The pseudo-linear regression of y(t) on [−y(t−1…t−na), u(t−nk…), ê(t−1…t−nc)] gives
//!    (A, B, C) (Hannan–Rissanen), C reflected into |z| < 0.999 (`super::problem`). Both
//!    regressions use the shift structure of their columns (`shifted_lstsq`, h = δ); a plain
//!    ARX(na, nb) is the fallback when the data are too short or a regression fails.
//! 3. ε is affine in the initial states, ε = ε₀ + G x, so x = −(GᵀG + I)⁻¹ Gᵀε₀ (cm) minimises
//!    Σε² + Σx² for that (A, B, C) ([`Problem::optimal_states`]).

use nalgebra::{DMatrix, DVector};

use super::super::IdentError;
use super::super::arx::{arx_ls_opt, arx_n0, lstsq_fast};
use super::super::structured::{prior_states, shifted_lstsq};
use super::problem::Problem;

impl Problem<'_> {
    /// Start value: high-order ARX, then pseudo-linear regression (Hannan–Rissanen).
    pub(super) fn start(&self) -> Result<Vec<f64>, IdentError> {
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
    pub(super) fn optimal_states(&self, th: &mut [f64]) {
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
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::super::fixtures::problem_data;
    use super::*;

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
}
