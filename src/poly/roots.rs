//! Polynomial roots, the Schur–Cohn stability test and root reflection: the one root finder
//! of softpid, used by `ident` (poles, zeros, the ARMAX noise model) and `control` (transfer
//! functions, root locus, margins).
//!
//! Roots of p(z) = c₀ + c₁z + … + cₙzⁿ (coefficients dimensionless, z the complex shift
//! variable): exact zero roots are split off first (low zero coefficients), degrees 1 and 2
//! are solved in closed form (the quadratic in its cancellation-free form), higher degrees as
//! the eigenvalues of the companion matrix of p/cₙ via nalgebra's `Schur::try_new(m, ε,
//! max_niter)` — capped at 60·n sweeps, because the unshifted QR can cycle on some companion
//! matrices (nalgebra issue #611) — with the Aberth–Ehrlich simultaneous iteration (at most
//! 500 sweeps) as the fallback. Every root is then polished by at most 8 Newton steps on the
//! original polynomial, each accepted only while |p| decreases.
//!
//! **Non-convergence is an error, never a silent result:** an Aberth–Ehrlich root has
//! converged when its step is at round-off level, |δz| ≤ 4ε(1 + |z|); a root still moving
//! after the last sweep (clustered roots converge only linearly) is accepted only when it is
//! a root to working precision, |p(z)| ≤ (4n + 1)·ε·Σ|c_k||z|ᵏ (an exact root of p with each
//! coefficient perturbed by that relative amount). Otherwise [`roots`] returns
//! [`PolyError::NotConverged`]; the callers turn it into their layer's error
//! (`ControlError::RootsNotConverged`, `IdentError::Numerical`).
//!
//! [`is_schur_stable`] decides "all roots strictly inside |z| = 1" without computing roots,
//! by the Schur–Cohn–Jury recursion (marginal cases within 10⁻¹³ count as unstable);
//! [`within_radius`] applies it to p(ρz) for "all roots of modulus < ρ".
//! [`reflect_outside`] moves roots of modulus ≥ ρ to 1/z̄ (modulus capped at ρ), which keeps
//! |p(e^{jω})| up to a constant gain (the spectral factor of a noise model).

use nalgebra::{DMatrix, Schur};

use super::{C64, Poly, PolyError};

/// Iteration cap for the Schur decomposition, per unit of degree.
const SCHUR_ITER_PER_DEG: usize = 60;
/// Iteration cap for the Aberth–Ehrlich fallback.
const ABERTH_MAX_ITER: usize = 500;

/// Which root finder to use (the default tries the companion matrix first).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RootMethod {
    /// Companion-matrix eigenvalues, Aberth–Ehrlich if Schur hits its cap.
    Companion,
    /// Aberth–Ehrlich only.
    Aberth,
}

/// All roots of `p` (with multiplicity), companion matrix first. See the module header.
pub fn roots(p: &Poly) -> Result<Vec<C64>, PolyError> {
    roots_with(p, RootMethod::Companion)
}

/// All roots of `p` with the chosen method.
pub fn roots_with(p: &Poly, method: RootMethod) -> Result<Vec<C64>, PolyError> {
    if !p.is_finite() {
        return Err(PolyError::NotFinite);
    }
    if p.is_zero() {
        return Err(PolyError::ZeroPolynomial);
    }
    let c = p.coeffs();
    let nzero = c.iter().take_while(|x| **x == 0.0).count();
    let mut out = vec![C64::new(0.0, 0.0); nzero];
    let q = Poly::new(c[nzero..].to_vec());
    let n = q.degree();
    let found = match n {
        0 => Vec::new(),
        1 => vec![C64::new(-q.coeff(0) / q.coeff(1), 0.0)],
        2 => quadratic(q.coeff(2), q.coeff(1), q.coeff(0)),
        _ => {
            let raw = match method {
                RootMethod::Companion => match companion_eigenvalues(&q) {
                    Some(r) => r,
                    None => aberth(&q, None, ABERTH_MAX_ITER)
                        .ok_or(PolyError::NotConverged { degree: n })?,
                },
                RootMethod::Aberth => aberth(&q, None, ABERTH_MAX_ITER)
                    .ok_or(PolyError::NotConverged { degree: n })?,
            };
            raw.into_iter().map(|z| polish(&q, z)).collect()
        }
    };
    out.extend(found);
    Ok(out)
}

/// Roots of a·z² + b·z + c without cancellation (a ≠ 0).
fn quadratic(a: f64, b: f64, c: f64) -> Vec<C64> {
    let disc = b * b - 4.0 * a * c;
    if disc >= 0.0 {
        let s = disc.sqrt();
        let qv = -0.5 * (b + b.signum() * s);
        if qv == 0.0 {
            return vec![C64::new(0.0, 0.0), C64::new(0.0, 0.0)];
        }
        vec![C64::new(qv / a, 0.0), C64::new(c / qv, 0.0)]
    } else {
        let re = -b / (2.0 * a);
        let im = (-disc).sqrt() / (2.0 * a.abs());
        vec![C64::new(re, im), C64::new(re, -im)]
    }
}

/// Eigenvalues of the companion matrix of `q` (degree ≥ 3), or `None` if Schur hits its cap.
fn companion_eigenvalues(q: &Poly) -> Option<Vec<C64>> {
    let n = q.degree();
    let lead = q.leading();
    // Frobenius companion, first row −c_{n−1..0}/cₙ, ones on the subdiagonal.
    let m = DMatrix::from_fn(n, n, |i, j| {
        if i == 0 {
            -q.coeff(n - 1 - j) / lead
        } else if i == j + 1 {
            1.0
        } else {
            0.0
        }
    });
    let schur = Schur::try_new(m, f64::EPSILON, SCHUR_ITER_PER_DEG * n)?;
    let ev = schur.complex_eigenvalues();
    let v: Vec<C64> = ev.iter().copied().collect();
    v.iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
        .then_some(v)
}

/// Newton polishing of one root on `p`: steps are accepted only while |p| decreases.
pub fn polish(p: &Poly, mut z: C64) -> C64 {
    let (mut fz, _) = p.eval_with_derivative(z);
    for _ in 0..8 {
        let (f, df) = p.eval_with_derivative(z);
        if df.norm() == 0.0 || f.norm() == 0.0 {
            break;
        }
        let zn = z - f / df;
        let (fzn, _) = p.eval_with_derivative(zn);
        if fzn.norm() >= fz.norm() || fzn.norm().is_nan() {
            break;
        }
        z = zn;
        fz = fzn;
    }
    z
}

/// Aberth–Ehrlich simultaneous iteration on `p` (degree ≥ 1). `init` gives starting points
/// (e.g. the roots at the previous gain of a root locus); without it they are spread on a
/// circle of the Cauchy-bound radius. Returns `None` if not converged within `max_iter`
/// sweeps: a root converged when its step is at round-off level, or, after the last sweep,
/// when |p| there is within the rounding error of evaluating p (module header).
pub fn aberth(p: &Poly, init: Option<&[C64]>, max_iter: usize) -> Option<Vec<C64>> {
    let n = p.degree();
    let dp = p.derivative();
    let mut z: Vec<C64> = match init {
        Some(v) if v.len() == n => v.to_vec(),
        _ => {
            let lead = p.leading().abs();
            let radius = 1.0
                + p.coeffs()[..n]
                    .iter()
                    .fold(0.0f64, |m, c| m.max(c.abs() / lead));
            // A little below the bound, at angles off the real axis so conjugate pairs split.
            let r0 = 0.5 * radius;
            (0..n)
                .map(|k| {
                    C64::from_polar(r0, 2.0 * std::f64::consts::PI * k as f64 / n as f64 + 0.4)
                })
                .collect()
        }
    };
    let mut done = vec![false; n];
    for _ in 0..max_iter {
        let mut all = true;
        for k in 0..n {
            if done[k] {
                continue;
            }
            let f = p.eval_complex(z[k]);
            let df = dp.eval_complex(z[k]);
            if f.norm() == 0.0 {
                done[k] = true;
                continue;
            }
            let w = f / df;
            let mut s = C64::new(0.0, 0.0);
            for (j, zj) in z.iter().enumerate() {
                if j != k {
                    s += (z[k] - zj).inv();
                }
            }
            let step = w / (C64::new(1.0, 0.0) - w * s);
            if !(step.re.is_finite() && step.im.is_finite()) {
                // Coincident iterates: nudge and keep going.
                let bump = C64::new(1e-8, 1e-8) * (1.0 + z[k].norm());
                z[k] += bump;
                all = false;
                continue;
            }
            z[k] -= step;
            if step.norm() <= 4.0 * f64::EPSILON * (1.0 + z[k].norm()) {
                done[k] = true;
            } else {
                all = false;
            }
        }
        if all {
            return Some(z);
        }
    }
    // Out of sweeps: the roots whose steps never reached round-off level (clustered roots,
    // where Aberth–Ehrlich converges only linearly) are accepted only if each is a root to
    // working precision — an exact root of p with every coefficient perturbed by at most
    // (4n + 1)·ε relative (the rounding error of Horner's rule); otherwise no result.
    z.iter()
        .zip(&done)
        .all(|(zk, ok)| *ok || at_working_precision(p, *zk))
        .then_some(z)
}

/// True when z is a root of `p` to working precision: |p(z)| ≤ (4n + 1)·ε·Σ|c_k|·|z|ᵏ
/// (the backward-error stopping test of Aberth's method).
fn at_working_precision(p: &Poly, z: C64) -> bool {
    if !(z.re.is_finite() && z.im.is_finite()) {
        return false;
    }
    let r = z.norm();
    let bound = p
        .coeffs()
        .iter()
        .rev()
        .fold(0.0, |acc, c| acc * r + c.abs());
    let tol = (4 * p.degree() + 1) as f64 * f64::EPSILON * bound;
    p.eval_complex(z).norm() <= tol
}

/// Warm-started Aberth–Ehrlich refinement in place, allocation-free: `coeffs` ascending
/// (degree n = `z.len()`, leading coefficient ≠ 0), `z` the starting points on entry and
/// the roots on success. Returns false (z unspecified) if not converged in `max_iter`
/// sweeps — the caller then falls back to [`roots`]. Used along a root locus, where the
/// roots at the previous gain are excellent starting points.
pub fn aberth_refine(coeffs: &[f64], z: &mut [C64], max_iter: usize) -> bool {
    let n = z.len();
    if coeffs.len() != n + 1 || n == 0 || n > 64 {
        return false;
    }
    // Bit k set: root k converged (its last step was at round-off level).
    let mut done: u64 = 0;
    let all_done: u64 = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
    for _ in 0..max_iter {
        for k in 0..n {
            if done & (1 << k) != 0 {
                continue;
            }
            let zk = z[k];
            let mut p = C64::new(0.0, 0.0);
            let mut dp = C64::new(0.0, 0.0);
            for c in coeffs.iter().rev() {
                dp = dp * zk + p;
                p = p * zk + c;
            }
            if p.norm_sqr() == 0.0 {
                done |= 1 << k;
                continue;
            }
            let w = p / dp;
            let mut s = C64::new(0.0, 0.0);
            for (j, zj) in z.iter().enumerate() {
                if j != k {
                    s += (zk - zj).inv();
                }
            }
            let step = w / (C64::new(1.0, 0.0) - w * s);
            if !(step.re.is_finite() && step.im.is_finite()) {
                return false;
            }
            z[k] = zk - step;
            if step.norm() <= 1e-14 * (1.0 + z[k].norm()) {
                done |= 1 << k;
            }
        }
        if done == all_done {
            return true;
        }
    }
    false
}

/// True when every root of `p` lies strictly inside the unit circle (Schur–Cohn–Jury
/// recursion; roots on the circle count as unstable). The zero polynomial is not stable.
pub fn is_schur_stable(p: &Poly) -> bool {
    if p.is_zero() || !p.is_finite() {
        return false;
    }
    let mut c: Vec<f64> = p.coeffs().to_vec();
    // Scale to avoid under/overflow as the recursion squares magnitudes.
    loop {
        let n = c.len() - 1;
        if n == 0 {
            return true;
        }
        let s = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for x in c.iter_mut() {
            *x /= s;
        }
        let a0 = c[0];
        let an = c[n];
        // Margin relative to the coefficient scale: marginal cases are "not stable".
        if a0.abs() >= an.abs() * (1.0 - 1e-13) {
            return false;
        }
        // (aₙ p(z) − a₀ p*(z)) / z, degree n − 1.
        let next: Vec<f64> = (1..=n).map(|k| an * c[k] - a0 * c[n - k]).collect();
        c = next;
    }
}

/// Imaginary parts at most this fraction of |z| are round-off of a real root
/// ([`roots_by_modulus`] sets them to zero).
const REAL_ROOT_REL_IM: f64 = 1e-13;

/// [`roots`] in a reader's order: decreasing modulus, then decreasing imaginary part, then
/// decreasing real part, with imaginary parts below 10⁻¹³·|z| (round-off of a real root) set
/// to zero so that real roots print as real. The pole and zero lists of a model use it.
pub fn roots_by_modulus(p: &Poly) -> Result<Vec<C64>, PolyError> {
    let mut out = roots(p)?;
    for z in &mut out {
        if z.im.abs() <= REAL_ROOT_REL_IM * z.norm().max(1e-300) {
            z.im = 0.0;
        }
    }
    out.sort_by(|x, y| {
        y.norm()
            .total_cmp(&x.norm())
            .then(y.im.total_cmp(&x.im))
            .then(y.re.total_cmp(&x.re))
    });
    Ok(out)
}

/// True when every root of `p` has modulus < `rho` (Schur–Cohn on p(ρz), whose roots are
/// those of p divided by ρ).
pub fn within_radius(p: &Poly, rho: f64) -> bool {
    let mut s = 1.0;
    let scaled: Vec<f64> = p
        .coeffs()
        .iter()
        .map(|c| {
            let out = c * s;
            s *= rho;
            out
        })
        .collect();
    is_schur_stable(&Poly::new(scaled))
}

/// The monic polynomial whose roots are those of `p`, with every root of modulus ≥ `rho`
/// reflected to 1/z̄ and its modulus capped at `rho` (so a root on the unit circle moves
/// inside). `p` is returned unchanged (not made monic) when all its roots are inside `rho`.
/// The roots are multiplied back in [`roots_by_modulus`] order.
pub fn reflect_outside(p: &Poly, rho: f64) -> Result<Poly, PolyError> {
    if within_radius(p, rho) {
        return Ok(p.clone());
    }
    let r: Vec<C64> = roots_by_modulus(p)?
        .into_iter()
        .map(|z| {
            let m = z.norm();
            if m >= rho {
                C64::from_polar((1.0 / m).min(rho), z.arg())
            } else {
                z
            }
        })
        .collect();
    Ok(Poly::from_roots(&r))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn roots_of_known_quartic_are_found() {
        // (z-0.5)(z+0.25)(z^2 - z + 0.5) roots 0.5, -0.25, 0.5±0.5i
        let p = Poly::from_roots(&[
            C64::new(0.5, 0.0),
            C64::new(-0.25, 0.0),
            C64::new(0.5, 0.5),
            C64::new(0.5, -0.5),
        ]);
        let r = roots_by_modulus(&p).unwrap();
        assert_eq!(r.len(), 4);
        let has = |z: C64| r.iter().any(|w| (w - z).norm() < 1e-12);
        assert!(has(C64::new(0.5, 0.5)) && has(C64::new(0.5, -0.5)));
        assert!(has(C64::new(0.5, 0.0)) && has(C64::new(-0.25, 0.0)));
    }

    #[test]
    fn leading_and_trailing_zeros_are_handled() {
        // Descending [0, 1, −0.5, 0]: z² − 0.5z, roots 0.5 and 0, in decreasing modulus.
        let r = roots_by_modulus(&Poly::from_descending(&[0.0, 1.0, -0.5, 0.0])).unwrap();
        assert_eq!(r.len(), 2);
        assert!((r[0].re - 0.5).abs() < 1e-15 && r[1].norm() == 0.0);
        assert_eq!(
            roots(&Poly::from_descending(&[0.0, 0.0])),
            Err(PolyError::ZeroPolynomial)
        );
    }

    #[test]
    fn aberth_fallback_finds_roots_of_wilkinson_like_polynomial() {
        let want: Vec<C64> = (1..=8).map(|k| C64::new(k as f64 / 10.0, 0.0)).collect();
        let p = Poly::from_roots(&want);
        let r = aberth(&p, None, ABERTH_MAX_ITER).unwrap();
        for w in want {
            assert!(r.iter().any(|z| (z - w).norm() < 1e-6), "{w}");
        }
    }

    #[test]
    fn aberth_without_enough_sweeps_reports_no_convergence() {
        let p = Poly::from_roots(&[
            C64::new(0.9, 0.1),
            C64::new(0.9, -0.1),
            C64::new(-0.3, 0.0),
            C64::new(0.2, 0.0),
        ]);
        assert_eq!(aberth(&p, None, 1), None);
    }

    #[test]
    fn non_finite_coefficients_are_an_error_not_roots() {
        let p = Poly::new(vec![1.0, f64::NAN, 2.0, 1.0]);
        assert_eq!(roots(&p), Err(PolyError::NotFinite));
    }

    #[test]
    fn schur_cohn_agrees_with_roots() {
        let d = Poly::from_descending;
        assert!(is_schur_stable(&d(&[1.0, -1.498, 0.728])));
        assert!(!is_schur_stable(&d(&[1.0, -2.0])));
        assert!(!is_schur_stable(&d(&[1.0, 0.0, 1.0])));
        assert!(is_schur_stable(&d(&[1.0])));
    }

    #[test]
    fn reflection_moves_roots_inside_the_unit_circle() {
        let d = Poly::from_descending;
        assert!(within_radius(&d(&[1.0, -0.9]), 0.95) && !within_radius(&d(&[1.0, -0.96]), 0.95));
        let c = reflect_outside(&d(&[1.0, 2.5, 1.0]), 0.999).unwrap(); // roots -2, -0.5
        assert!(is_schur_stable(&c));
        let r = roots(&c).unwrap();
        assert!(r.iter().all(|z| (z.norm() - 0.5).abs() < 1e-12));
    }

    proptest! {
        #[test]
        fn roots_rebuild_their_polynomial(coef in proptest::collection::vec(-2.0f64..2.0, 1..11)) {
            let mut p = vec![1.0];
            p.extend(coef);
            let p = Poly::from_descending(&p);
            let r = roots_by_modulus(&p).unwrap();
            prop_assert_eq!(r.len(), p.degree());
            let q = Poly::from_roots(&r);
            let scale = p.norm_inf().max(1.0);
            for (a, b) in p.coeffs().iter().zip(q.coeffs()) {
                prop_assert!((a - b).abs() < 1e-8 * scale.powi(3), "{:?} vs {:?}", p, q);
            }
        }
    }
}
