//! Levenberg–Marquardt on the ARMAX prediction-error problem, and the covariance at its end.
//!
//! Each iteration solves (H̃ + μ diag H̃) δ = −g̃ (H̃ = J̃ᵀJ̃, g̃ = J̃ᵀr̃ from
//! `super::problem`) by Cholesky, μ ×10 until the objective decreases, ÷10 after an accepted
//! step (μ ≥ 10⁻¹²). An accepted step that overshot — the parabola through φ(0), φ′(0) = 2g̃ᵀδ
//! and φ(1) has its minimum inside (0.05, 0.95) — is replaced by that point when it is lower
//! (a quadratic line search: the objective of over-parameterised orders is far from quadratic).
//! Every trial ϑ is kept in the feasible set of C (`Problem::keep_inside`,
//! `Problem::stabilise`).
//!
//! Stop (converged) when the Gauss–Newton step promises a relative improvement g̃ᵀH̃⁻¹g̃ below
//! `tolerance`, when three accepted steps in a row improve by less than `tolerance`
//! (relative), when one step cut back at the stability margin does (a minimum on the margin),
//! or when no damped step improves; at `max_iterations` not converged (reported).
//! Covariance: the θ block of (J_rᵀJ_r)⁻¹ at the final ϑ (initial states marginalised out by
//! the Schur complement), to be scaled by λ (cm²) by the caller.

use nalgebra::{Cholesky, DMatrix, DVector};

use super::super::IdentError;
use super::problem::{Eval, Problem, sumsq};

/// Accepted steps in a row that improve by less than the tolerance before the optimiser
/// stops (one is enough when the step was cut back at the stability margin of C).
pub(super) const STALL_STEPS: usize = 3;

/// Smallest Marquardt damping (relative to diag H): the "undamped" Gauss–Newton step.
pub(super) const MU_MIN: f64 = 1e-12;

/// The optimiser's outcome.
pub(super) struct Solution {
    pub(super) theta: Vec<f64>,
    pub(super) loss: f64,
    /// The θ block of (J_rᵀJ_r)⁻¹ (initial states marginalised out).
    pub(super) cov_unscaled: DMatrix<f64>,
    pub(super) iterations: usize,
    pub(super) converged: bool,
}

impl Problem<'_> {
    /// Quadratic line search along an accepted step δ = cand − th: with φ(α) the objective at
    /// th + αδ, φ(0), φ'(0) = 2gᵀδ and φ(1) give the parabola's minimiser α*; when it lies in
    /// (0.05, 0.95) (the step overshot: the gain ratio was low) and φ(α*) < φ(1), that point
    /// is returned instead.
    pub(super) fn line_search(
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
    /// Levenberg–Marquardt from ϑ₀ on the exact-likelihood least-squares form.
    pub(super) fn lm(
        &self,
        mut th: Vec<f64>,
        max_iter: usize,
        tol: f64,
    ) -> Result<Solution, IdentError> {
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

/// Solve (H + μ diag(H)) δ = −g by Cholesky, `None` if not positive definite.
pub(super) fn solve_damped(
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
pub(super) fn theta_block_inverse(h: &DMatrix<f64>, d: usize) -> Result<DMatrix<f64>, IdentError> {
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
pub(super) fn inverse_normal(h: &DMatrix<f64>) -> Result<DMatrix<f64>, IdentError> {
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
    use super::super::fixtures::{problem, problem_data};
    use super::*;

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
}
