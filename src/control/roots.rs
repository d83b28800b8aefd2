//! Polynomial roots and the Schur–Cohn stability test.
//!
//! Roots of p(z) = c₀ + c₁z + … + cₙzⁿ: exact zero roots are split off first (low zero
//! coefficients), degrees 1 and 2 are solved in closed form (the quadratic in its
//! cancellation-free form), higher degrees as the eigenvalues of the companion matrix of
//! p/cₙ via nalgebra's `Schur::try_new(m, ε, max_niter)` — capped, because the unshifted
//! QR can cycle on some companion matrices (nalgebra issue #611) — with the Aberth–Ehrlich
//! simultaneous iteration as the fallback. Every root is then polished by Newton steps on
//! the original polynomial, accepted only while |p| decreases.
//!
//! [`is_schur_stable`] decides "all roots strictly inside |z| = 1" without computing roots,
//! by the Schur–Cohn–Jury recursion.

use nalgebra::{DMatrix, Schur};

use super::ControlError;
use super::poly::{C64, Poly};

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
pub fn roots(p: &Poly) -> Result<Vec<C64>, ControlError> {
    roots_with(p, RootMethod::Companion)
}

/// All roots of `p` with the chosen method.
pub fn roots_with(p: &Poly, method: RootMethod) -> Result<Vec<C64>, ControlError> {
    if !p.is_finite() {
        return Err(ControlError::NotFinite { what: "polynomial" });
    }
    if p.is_zero() {
        return Err(ControlError::ZeroDenominator);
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
                        .ok_or(ControlError::RootsNotConverged { degree: n })?,
                },
                RootMethod::Aberth => aberth(&q, None, ABERTH_MAX_ITER)
                    .ok_or(ControlError::RootsNotConverged { degree: n })?,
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
/// circle of the Cauchy-bound radius. Returns `None` if not converged within `max_iter`.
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
    None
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
