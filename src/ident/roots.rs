//! Polynomial roots, stability and root reflection (crate-private; to be unified with the
//! control module's polynomial type later).
//!
//! A coefficient slice `p = [p₀, p₁, …, p_n]` is read in descending powers of z,
//! p₀ zⁿ + p₁ zⁿ⁻¹ + … + p_n. A q⁻¹ polynomial 1 + a₁q⁻¹ + … + a_n q⁻ⁿ has the same slice:
//! its z-roots are those of zⁿ A(z⁻¹), so poles and zeros come straight from `a`, `b`, `c`.
//!
//! Roots: eigenvalues of the companion matrix by `Schur::try_new` with an iteration cap
//! (nalgebra issue #611: Schur can otherwise loop), falling back to the Aberth–Ehrlich
//! simultaneous iteration, then polished by two Newton steps on the original polynomial.
//! Stability uses the Schur–Cohn (Jury) step-down recursion, which needs no roots.

use nalgebra::{Complex, DMatrix, Schur};

use super::IdentError;

type C64 = Complex<f64>;

/// Radius a reflected root is capped at, so a root exactly on the unit circle moves inside.
pub(crate) const MAX_REFLECTED_RADIUS: f64 = 0.999;

/// Evaluate p and p' at z (Horner).
fn horner(p: &[f64], z: C64) -> (C64, C64) {
    let mut v = C64::new(0.0, 0.0);
    let mut d = C64::new(0.0, 0.0);
    for &c in p {
        d = d * z + v;
        v = v * z + c;
    }
    (v, d)
}

/// All complex roots of `p` (descending powers), sorted by decreasing modulus, then by
/// decreasing imaginary part. Leading exact zeros are dropped (lower degree).
pub(crate) fn roots(p: &[f64]) -> Result<Vec<C64>, IdentError> {
    if p.iter().any(|v| !v.is_finite()) {
        return Err(IdentError::Numerical(
            "polynomial roots (non-finite coefficient)",
        ));
    }
    let first = p.iter().position(|&v| v != 0.0);
    let Some(first) = first else {
        return Ok(Vec::new());
    };
    let mut p = &p[first..];
    let mut out = Vec::with_capacity(p.len());
    while p.len() > 1 && p[p.len() - 1] == 0.0 {
        out.push(C64::new(0.0, 0.0));
        p = &p[..p.len() - 1];
    }
    let n = p.len() - 1;
    match n {
        0 => {}
        1 => out.push(C64::new(-p[1] / p[0], 0.0)),
        2 => out.extend(quadratic(p[0], p[1], p[2])),
        _ => {
            let mut r = companion_eigen(p).unwrap_or_default();
            if r.len() != n || r.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
                r = aberth(p)?;
            }
            for z in &mut r {
                *z = polish(p, *z);
            }
            out.extend(r);
        }
    }
    // Clean tiny imaginary parts of real roots, keep conjugate pairs exact.
    for z in &mut out {
        if z.im.abs() <= 1e-13 * z.norm().max(1e-300) {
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

/// Roots of a z² + b z + c, avoiding cancellation.
fn quadratic(a: f64, b: f64, c: f64) -> [C64; 2] {
    let disc = b * b - 4.0 * a * c;
    if disc >= 0.0 {
        let s = disc.sqrt();
        let q = -0.5 * (b + b.signum() * s);
        let q = if q == 0.0 { -0.5 * s } else { q };
        let r1 = q / a;
        let r2 = if q != 0.0 { c / q } else { 0.0 };
        [C64::new(r1, 0.0), C64::new(r2, 0.0)]
    } else {
        let re = -b / (2.0 * a);
        let im = (-disc).sqrt() / (2.0 * a).abs();
        [C64::new(re, im), C64::new(re, -im)]
    }
}

/// Eigenvalues of the companion matrix, or `None` when the capped Schur iteration fails.
fn companion_eigen(p: &[f64]) -> Option<Vec<C64>> {
    let n = p.len() - 1;
    let mut m = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        m[(0, j)] = -p[j + 1] / p[0];
    }
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    let schur = Schur::try_new(m, f64::EPSILON, 100 * n.max(10))?;
    Some(schur.complex_eigenvalues().iter().copied().collect())
}

/// Aberth–Ehrlich simultaneous iteration (fallback), capped at 500 sweeps.
fn aberth(p: &[f64]) -> Result<Vec<C64>, IdentError> {
    let n = p.len() - 1;
    // Cauchy bound on the root moduli.
    let bound = 1.0 + p[1..].iter().fold(0.0f64, |m, c| m.max((c / p[0]).abs()));
    let mut z: Vec<C64> = (0..n)
        .map(|k| {
            let ang = 2.0 * std::f64::consts::PI * (k as f64 + 0.25) / n as f64 + 0.4;
            C64::from_polar(0.5 * bound, ang)
        })
        .collect();
    for _ in 0..500 {
        let mut maxstep = 0.0f64;
        for i in 0..n {
            let (v, d) = horner(p, z[i]);
            if v.norm() == 0.0 {
                continue;
            }
            let ratio = v / d;
            let mut s = C64::new(0.0, 0.0);
            for (j, zj) in z.iter().enumerate() {
                if j != i {
                    s += C64::new(1.0, 0.0) / (z[i] - zj);
                }
            }
            let w = ratio / (C64::new(1.0, 0.0) - ratio * s);
            if w.re.is_finite() && w.im.is_finite() {
                z[i] -= w;
                maxstep = maxstep.max(w.norm() / z[i].norm().max(1e-12));
            }
        }
        if maxstep < 1e-15 {
            return Ok(z);
        }
    }
    if z.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
        // Converged to working precision but stalled on the stopping test: accept.
        Ok(z)
    } else {
        Err(IdentError::Numerical("polynomial roots (Aberth iteration)"))
    }
}

/// Two Newton steps, each kept only if it reduces |p(z)|.
fn polish(p: &[f64], mut z: C64) -> C64 {
    for _ in 0..2 {
        let (v, d) = horner(p, z);
        if d.norm() == 0.0 {
            break;
        }
        let cand = z - v / d;
        if horner(p, cand).0.norm() < v.norm() {
            z = cand;
        } else {
            break;
        }
    }
    z
}

/// True when the monic q⁻¹ polynomial `[1, c₁, …, c_n]` has every z-root strictly inside
/// the unit circle (Schur–Cohn step-down: all reflection coefficients |k| < 1).
pub(crate) fn is_stable(c: &[f64]) -> bool {
    let mut a: Vec<f64> = c.to_vec();
    if a.is_empty() || a[0] == 0.0 || a.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let lead = a[0];
    for v in &mut a {
        *v /= lead;
    }
    while a.len() > 1 {
        let m = a.len() - 1;
        let k = a[m];
        if k.abs() >= 1.0 {
            return false;
        }
        let den = 1.0 - k * k;
        let next: Vec<f64> = (0..m).map(|i| (a[i] - k * a[m - i]) / den).collect();
        a = next;
    }
    true
}

/// True when every z-root of the monic `c` has modulus < `rho` (Schur–Cohn on c(ρz)).
pub(crate) fn within_radius(c: &[f64], rho: f64) -> bool {
    let mut s = 1.0;
    let scaled: Vec<f64> = c
        .iter()
        .map(|v| {
            let out = v * s;
            s /= rho;
            out
        })
        .collect();
    is_stable(&scaled)
}

/// Monic real polynomial (descending powers) with the given roots (conjugate pairs assumed).
pub(crate) fn poly_from_roots(r: &[C64]) -> Vec<f64> {
    let mut p = vec![C64::new(1.0, 0.0)];
    for &z in r {
        let mut next = vec![C64::new(0.0, 0.0); p.len() + 1];
        for (i, &c) in p.iter().enumerate() {
            next[i] += c;
            next[i + 1] -= c * z;
        }
        p = next;
    }
    p.iter().map(|c| c.re).collect()
}

/// Reflect the roots of the monic q⁻¹ polynomial `c` of modulus ≥ [`MAX_REFLECTED_RADIUS`]
/// to 1/z̄ (modulus capped at [`MAX_REFLECTED_RADIUS`]); the spectrum of C e is unchanged up
/// to a gain, as MATLAB does to keep the noise model minimum phase.
pub(crate) fn reflect_unstable(c: &[f64]) -> Result<Vec<f64>, IdentError> {
    if within_radius(c, MAX_REFLECTED_RADIUS) {
        return Ok(c.to_vec());
    }
    let r = roots(c)?;
    let r: Vec<C64> = r
        .into_iter()
        .map(|z| {
            let rho = z.norm();
            if rho >= MAX_REFLECTED_RADIUS {
                C64::from_polar((1.0 / rho).min(MAX_REFLECTED_RADIUS), z.arg())
            } else {
                z
            }
        })
        .collect();
    let mut p = poly_from_roots(&r);
    p.resize(c.len(), 0.0);
    Ok(p)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn roots_of_known_quartic_are_found() {
        // (z-0.5)(z+0.25)(z^2 - z + 0.5) roots 0.5, -0.25, 0.5±0.5i
        let p = poly_from_roots(&[
            C64::new(0.5, 0.0),
            C64::new(-0.25, 0.0),
            C64::new(0.5, 0.5),
            C64::new(0.5, -0.5),
        ]);
        let r = roots(&p).unwrap();
        assert_eq!(r.len(), 4);
        let has = |z: C64| r.iter().any(|w| (w - z).norm() < 1e-12);
        assert!(has(C64::new(0.5, 0.5)) && has(C64::new(0.5, -0.5)));
        assert!(has(C64::new(0.5, 0.0)) && has(C64::new(-0.25, 0.0)));
    }

    #[test]
    fn leading_and_trailing_zeros_are_handled() {
        let r = roots(&[0.0, 1.0, -0.5, 0.0]).unwrap();
        assert_eq!(r.len(), 2);
        assert!((r[0].re - 0.5).abs() < 1e-15 && r[1].norm() == 0.0);
        assert!(roots(&[0.0, 0.0]).unwrap().is_empty());
    }

    #[test]
    fn aberth_fallback_finds_roots_of_wilkinson_like_polynomial() {
        let want: Vec<C64> = (1..=8).map(|k| C64::new(k as f64 / 10.0, 0.0)).collect();
        let p = poly_from_roots(&want);
        let r = aberth(&p).unwrap();
        for w in want {
            assert!(r.iter().any(|z| (z - w).norm() < 1e-6), "{w}");
        }
    }

    #[test]
    fn schur_cohn_agrees_with_roots() {
        assert!(is_stable(&[1.0, -1.498, 0.728]));
        assert!(!is_stable(&[1.0, -2.0]));
        assert!(!is_stable(&[1.0, 0.0, 1.0]));
        assert!(is_stable(&[1.0]));
    }

    #[test]
    fn reflection_moves_roots_inside_the_unit_circle() {
        assert!(within_radius(&[1.0, -0.9], 0.95) && !within_radius(&[1.0, -0.96], 0.95));
        let c = reflect_unstable(&[1.0, 2.5, 1.0]).unwrap(); // roots -2, -0.5
        assert!(is_stable(&c));
        let r = roots(&c).unwrap();
        assert!(r.iter().all(|z| (z.norm() - 0.5).abs() < 1e-12));
    }

    proptest! {
        #[test]
        fn roots_rebuild_their_polynomial(coef in proptest::collection::vec(-2.0f64..2.0, 1..11)) {
            let mut p = vec![1.0];
            p.extend(coef);
            let r = roots(&p).unwrap();
            prop_assert_eq!(r.len(), p.len() - 1);
            let q = poly_from_roots(&r);
            let scale = p.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (a, b) in p.iter().zip(&q) {
                prop_assert!((a - b).abs() < 1e-8 * scale.powi(3), "{:?} vs {:?}", p, q);
            }
        }
    }
}
