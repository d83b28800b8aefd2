//! Polynomials and roots: ordering conventions, arithmetic, root finding (companion matrix
//! and the Aberth–Ehrlich fallback) and the Schur–Cohn stability test.
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use softpid::control::{C64, Poly};
use softpid::poly::roots::{RootMethod, is_schur_stable, roots_with};

#[test]
fn coefficients_are_ascending_and_q_inverse_form_round_trips() {
    let p = Poly::from_descending(&[1.0, -1.8962, 0.9734]);
    assert_eq!(p.coeffs(), &[0.9734, -1.8962, 1.0]);
    assert_eq!(p.to_descending(), vec![1.0, -1.8962, 0.9734]);
    // q⁻¹ form: 1 − 1.8962q⁻¹ + 0.9734q⁻² times z².
    assert_eq!(Poly::from_q_inv(&[1.0, -1.8962, 0.9734], 2), p);
    assert_eq!(p.to_q_inv(2), vec![1.0, -1.8962, 0.9734]);
    // A larger window multiplies by z: z³ A(z⁻¹).
    assert_eq!(
        Poly::from_q_inv(&[1.0, -0.5], 3).coeffs(),
        &[0.0, 0.0, -0.5, 1.0]
    );
    // Exact trailing zeros are not part of the degree.
    assert_eq!(Poly::new(vec![1.0, 2.0, 0.0, 0.0]).degree(), 1);
    assert!(Poly::new(vec![0.0]).is_zero());
}

#[test]
fn arithmetic_division_and_derivative_are_exact_on_small_integers() {
    let a = Poly::new(vec![-1.0, 1.0]); // z − 1
    let b = Poly::new(vec![1.0, 1.0]); // z + 1
    let p = &a * &b;
    assert_eq!(p.coeffs(), &[-1.0, 0.0, 1.0]);
    let (q, r) = p.div_rem(&a).unwrap();
    assert_eq!(q, b);
    assert!(r.is_zero());
    let (q, r) = Poly::new(vec![3.0, 0.0, 1.0]).div_rem(&a).unwrap();
    assert_eq!(q.coeffs(), &[1.0, 1.0]);
    assert_eq!(r.coeffs(), &[4.0]);
    assert_eq!(p.derivative().coeffs(), &[0.0, 2.0]);
    assert_eq!((&a + &b).coeffs(), &[0.0, 2.0]);
    assert_eq!((&a - &a), Poly::zero());
    assert_eq!(p.eval(3.0), 8.0);
    let z = C64::new(0.0, 1.0);
    assert_eq!(p.eval_complex(z), C64::new(-2.0, 0.0));
    assert_eq!(p.reversed(2).coeffs(), &[1.0, 0.0, -1.0]);
}

#[test]
fn zero_roots_are_exact_and_low_degrees_are_closed_form() {
    let p = Poly::new(vec![0.0, 0.0, -0.3, 1.0]); // z²(z − 0.3)
    let mut r = p.roots().unwrap();
    r.sort_by(|a, b| a.re.total_cmp(&b.re));
    assert_eq!(r[0], C64::new(0.0, 0.0));
    assert_eq!(r[1], C64::new(0.0, 0.0));
    assert!((r[2].re - 0.3).abs() < 1e-16);
    // Quadratic with a tiny root: no cancellation.
    let q = Poly::new(vec![1e-10, -1.0, 1.0]);
    let mut r = q.roots().unwrap();
    r.sort_by(|a, b| a.re.total_cmp(&b.re));
    assert!((r[0].re - 1.0000000001e-10).abs() < 1e-24);
}

#[test]
fn invalid_polynomials_are_errors_not_nan() {
    assert!(Poly::zero().roots().is_err());
    assert!(Poly::new(vec![1.0, f64::NAN, 1.0]).roots().is_err());
    assert!(Poly::new(vec![1.0, 2.0]).div_rem(&Poly::zero()).is_err());
}

#[test]
fn aberth_fallback_agrees_with_the_companion_matrix() {
    let p = Poly::from_roots(&[
        C64::new(0.9, 0.3),
        C64::new(0.9, -0.3),
        C64::new(-0.4, 0.0),
        C64::new(0.2, 0.0),
        C64::new(1.5, 0.0),
    ]);
    let mut a = roots_with(&p, RootMethod::Companion).unwrap();
    let mut b = roots_with(&p, RootMethod::Aberth).unwrap();
    let key = |z: &C64| (z.re * 1e6).round() as i64 * 1_000_000 + (z.im * 1e6).round() as i64;
    a.sort_by_key(key);
    b.sort_by_key(key);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).norm() < 1e-12, "{x} vs {y}");
    }
}

#[test]
fn multiple_root_is_found_to_the_expected_accuracy() {
    // (z − 0.5)³: a triple root is only determined to ~ε^(1/3).
    let p = Poly::from_roots(&[C64::new(0.5, 0.0); 3]);
    for r in p.roots().unwrap() {
        assert!((r - C64::new(0.5, 0.0)).norm() < 1e-4);
    }
}

#[test]
fn schur_cohn_matches_known_cases() {
    assert!(is_schur_stable(&Poly::from_descending(&[
        1.0, -1.8962, 0.9734
    ])));
    assert!(!is_schur_stable(&Poly::from_descending(&[1.0, -2.0, 1.0]))); // double root at 1
    assert!(!is_schur_stable(&Poly::from_descending(&[1.0, 1.0]))); // root at −1
    assert!(is_schur_stable(&Poly::constant(3.0)));
    assert!(!is_schur_stable(&Poly::zero()));
}

fn roots_strategy() -> impl Strategy<Value = Vec<C64>> {
    // Up to 4 real roots and 3 conjugate pairs, |z| ≤ 1.8, kept apart so they are well
    // conditioned.
    (
        prop::collection::vec(-1.8f64..1.8, 0..4),
        prop::collection::vec((0.05f64..1.8, 0.2f64..3.0), 0..3),
    )
        .prop_map(|(re, pairs)| {
            let mut v: Vec<C64> = re.into_iter().map(|x| C64::new(x, 0.0)).collect();
            for (r, th) in pairs {
                let z = C64::from_polar(r, th);
                v.push(z);
                v.push(z.conj());
            }
            v
        })
        .prop_filter("separated roots", |v| {
            !v.is_empty()
                && v.iter().enumerate().all(|(i, a)| {
                    v.iter()
                        .enumerate()
                        .all(|(j, b)| i == j || (a - b).norm() > 0.05)
                })
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn roots_rebuild_their_polynomial(roots in roots_strategy(), lead in 0.1f64..10.0) {
        let p = Poly::from_roots(&roots).scale(lead);
        let found = p.roots().unwrap();
        prop_assert_eq!(found.len(), roots.len());
        let q = Poly::from_roots(&found).scale(lead);
        let scale = p.norm_inf();
        for k in 0..=p.degree() {
            prop_assert!((p.coeff(k) - q.coeff(k)).abs() <= 1e-9 * scale,
                "coefficient {} differs: {} vs {}", k, p.coeff(k), q.coeff(k));
        }
        // And every root has a tiny residual relative to Σ|cₖ||z|ᵏ.
        for z in &found {
            let bound: f64 = p.coeffs().iter().enumerate().map(|(k, c)| c.abs() * z.norm().powi(k as i32)).sum();
            prop_assert!(p.eval_complex(*z).norm() <= 1e-12 * bound);
        }
    }

    #[test]
    fn random_coefficient_polynomials_have_small_residuals(c in prop::collection::vec(-5.0f64..5.0, 2..12)) {
        let mut c = c;
        if c.last().is_some_and(|x| x.abs() < 0.1) { c.push(1.0); }
        let p = Poly::new(c);
        for z in p.roots().unwrap() {
            let bound: f64 = p.coeffs().iter().enumerate().map(|(k, c)| c.abs() * z.norm().powi(k as i32)).sum();
            prop_assert!(p.eval_complex(z).norm() <= 1e-10 * bound, "residual at {}", z);
        }
    }

    #[test]
    fn schur_cohn_agrees_with_the_largest_root(roots in roots_strategy()) {
        let p = Poly::from_roots(&roots);
        let rmax = roots.iter().map(|z| z.norm()).fold(0.0, f64::max);
        prop_assume!((rmax - 1.0).abs() > 1e-6);
        prop_assert_eq!(is_schur_stable(&p), rmax < 1.0);
    }
}

#[test]
fn nalgebra_issue_611_companion_matrix_falls_back_and_terminates() {
    // dimforge/nalgebra#611: the companion matrix of 434.396 z¹⁰ − 770.970 makes the
    // unshifted Schur iteration cycle (sebcrozet: "loops indefinitely"). With the cap,
    // Schur gives up and Aberth–Ehrlich finds the ten roots of modulus (770.97/434.40)^(1/10).
    let p = Poly::monomial(434.3959909081459, 10) - Poly::constant(770.9700059294701);
    let m = nalgebra::DMatrix::from_fn(10, 10, |i, j| {
        if i == 0 {
            -p.coeff(9 - j) / p.leading()
        } else if i == j + 1 {
            1.0
        } else {
            0.0
        }
    });
    let schur_converged = nalgebra::Schur::try_new(m, f64::EPSILON, 600).is_some();
    let r = p.roots().unwrap();
    assert_eq!(r.len(), 10);
    let modulus = (770.9700059294701f64 / 434.3959909081459).powf(0.1);
    for z in &r {
        assert!((z.norm() - modulus).abs() < 1e-12, "{z}");
        assert!(p.eval_complex(*z).norm() < 1e-9);
    }
    // This test exists to exercise the fallback: if a newer nalgebra converges here, find
    // another cycling matrix for it.
    assert!(
        !schur_converged,
        "nalgebra 0.35 Schur cycles on this matrix; the fallback path is what is tested"
    );
}
