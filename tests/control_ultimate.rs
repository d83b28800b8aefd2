//! Exact ultimate gain and period: closed-form cases, the python-control anchor plant and
//! the identified finger models (tests/data/reference/closedloop, nk = 1).
#![allow(clippy::unwrap_used)]

mod control_common;

use control_common::{anchor_plant, load_model, rel};
use softpid::control::rlocus::LocusProblem;
use softpid::control::ultimate::{crossings, ultimate, ultimate_p_only};
use softpid::control::{Poly, Tf};

const PI: f64 = std::f64::consts::PI;

#[test]
fn first_order_plant_crosses_at_minus_one_with_ku_one_plus_a_over_b() {
    // 1 + K·b/(z − a): pole at a − K·b reaches −1 at K = (1 + a)/b.
    let (a, b, ts) = (0.8, 0.05, 0.01);
    let g = Tf::new(Poly::constant(b), Poly::new(vec![-a, 1.0]), ts).unwrap();
    let u = ultimate_p_only(&g, false).unwrap().unwrap();
    assert!(rel(u.ku, (1.0 + a) / b) < 1e-12);
    assert!(u.at_minus_one && u.theta == PI);
    assert_eq!(u.pu, Some(2.0 * ts));
    assert!(rel(u.wu, PI / ts) < 1e-15);
    assert!(u.stable_below);
}

#[test]
fn negative_gain_plant_crosses_at_plus_one_without_a_period() {
    // 1 − K·b/(z − a): pole at a + K·b reaches +1 at K = (1 − a)/b; no oscillation.
    let (a, b) = (0.8, 0.05);
    let g = Tf::new(Poly::constant(-b), Poly::new(vec![-a, 1.0]), 0.01).unwrap();
    let u = ultimate_p_only(&g, false).unwrap().unwrap();
    assert!(rel(u.ku, (1.0 - a) / b) < 1e-12);
    assert_eq!(u.theta, 0.0);
    assert_eq!(u.pu, None);
}

#[test]
fn second_order_loop_oscillates_at_the_hand_computed_angle() {
    // 1 + K/(z(z − a)): z² − a z + K, complex pair with |z|² = K → ku = 1, cos θu = a/2.
    // For a = 1.2 the real root near 1.2 makes small gains unstable: stable only on (0.2, 1).
    let a = 0.9;
    let ts = 0.02;
    let g = Tf::new(Poly::constant(1.0), Poly::new(vec![0.0, -a, 1.0]), ts).unwrap();
    let u = ultimate_p_only(&g, false).unwrap().unwrap();
    let th = (a / 2.0f64).acos();
    assert!(rel(u.ku, 1.0) < 1e-12, "{}", u.ku);
    assert!(rel(u.theta, th) < 1e-12);
    assert!(rel(u.pu.unwrap(), 2.0 * PI * ts / th) < 1e-12);
    let g2 = Tf::new(Poly::constant(1.0), Poly::new(vec![0.0, -1.2, 1.0]), ts).unwrap();
    let u2 = ultimate_p_only(&g2, false).unwrap().unwrap();
    assert!(rel(u2.ku, 0.2) < 1e-12 && u2.theta == 0.0);
    assert!(!u2.stable_below, "unstable below the first crossing");
    let iv = LocusProblem::of_loop(&g2).stable_intervals().unwrap();
    assert_eq!(iv.len(), 1);
    assert!(rel(iv[0].lo, 0.2) < 1e-12 && rel(iv[0].hi.unwrap(), 1.0) < 1e-12);
}

#[test]
fn extra_integrator_on_a_first_order_plant_has_the_closed_form_ultimate_point() {
    // (z − 1)(z − a) + K·ts·b = z² − (1 + a) z + a + K·ts·b: |z|² = 1 at ku = (1 − a)/(ts·b),
    // cos θu = (1 + a)/2.
    let (a, b, ts) = (0.9, 0.1, 0.01);
    let g = Tf::new(Poly::constant(b), Poly::new(vec![-a, 1.0]), ts).unwrap();
    let u = ultimate_p_only(&g, true).unwrap().unwrap();
    assert!(rel(u.ku, (1.0 - a) / (ts * b)) < 1e-10, "{}", u.ku);
    assert!(rel(u.theta, ((1.0 + a) / 2.0f64).acos()) < 1e-9);
    assert!(u.stable_below);
}

#[test]
fn a_locus_that_never_reaches_the_circle_has_no_finite_ultimate_gain() {
    // (z − 0.5)/(z − 0.2): the pole moves from 0.2 towards the zero at 0.5.
    let g = Tf::new(Poly::new(vec![-0.5, 1.0]), Poly::new(vec![-0.2, 1.0]), 0.01).unwrap();
    assert_eq!(ultimate_p_only(&g, false).unwrap(), None);
    let iv = LocusProblem::of_loop(&g).stable_intervals().unwrap();
    assert_eq!(iv.len(), 1);
    assert_eq!(iv[0].lo, 0.0);
    assert_eq!(iv[0].hi, None);
}

#[test]
fn anchor_plant_with_extra_integrator_matches_python_control_anchor() {
    // the peer script `control_anchor.py` (tests/data/reference/README.md) (numpy roots of D(z)N(1/z) − D(1/z)N(z),
    // Newton-polished): Ku = 248.22585974681905, Pu = 0.22492143730487782 s,
    // ωu = 27.9350220346619 rad/s. python-control's margin() gives 248.226515 (2.6e-6 off).
    let u = ultimate_p_only(&anchor_plant(), true).unwrap().unwrap();
    assert!(rel(u.ku, 248.22585974681905) < 1e-9);
    assert!(rel(u.pu.unwrap(), 0.22492143730487782) < 1e-9);
    assert!(rel(u.wu, 27.9350220346619) < 1e-9);
    // A closed-loop pole is exactly on the circle at ku.
    let l = Tf::integrator(0.01)
        .unwrap()
        .series(&anchor_plant())
        .unwrap();
    let p = LocusProblem::of_loop(&l);
    let rmax = p
        .char_poly(u.ku)
        .roots()
        .unwrap()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    assert!((rmax - 1.0).abs() < 1e-12);
    assert!(p.is_stable(u.ku * (1.0 - 1e-9)) && !p.is_stable(u.ku * (1.0 + 1e-9)));
}

#[test]
fn finger_models_ultimate_points_match_the_anchor_method() {
    // Reference values: the anchor's ultimate() (numpy, polished) run on the closedloop
    // models with the extra integrator; the P-only values at z = −1 are −D(−1)/N(−1)
    // (the anchor's ultimate() finds no crossing in 0 < θ < π for these models and fails).
    let cases = [
        (
            "armax2",
            110.96104263100486,
            0.16309053392700767,
            347.7171926529364,
            None,
        ),
        (
            "arx2",
            252.21105208542542,
            0.15115948091280085,
            102.32981031121618,
            None,
        ),
        (
            "armax3",
            82.54909936307617,
            0.16216830903280435,
            56.275711314485235,
            None,
        ),
        (
            "armax4",
            79.48983557673839,
            0.1620821885465764,
            42.124733851279515,
            Some(0.027913621374415838),
        ),
        (
            "arx4",
            80.51376505227667,
            0.16210376809417754,
            41.47307880678926,
            Some(0.027940922972799546),
        ),
    ];
    for (name, ku_i, pu_i, ku_p, pu_p) in cases {
        let g = Tf::from_model(&load_model(name)).unwrap();
        let ui = ultimate_p_only(&g, true).unwrap().unwrap();
        assert!(rel(ui.ku, ku_i) < 1e-9, "{name}: {}", ui.ku);
        assert!(rel(ui.pu.unwrap(), pu_i) < 1e-9, "{name}");
        let up = ultimate_p_only(&g, false).unwrap().unwrap();
        assert!(rel(up.ku, ku_p) < 1e-9, "{name}: {}", up.ku);
        match pu_p {
            None => {
                // Second/third-order models: the P-only loop reaches the circle only at z = −1.
                assert!(up.at_minus_one, "{name}");
                assert_eq!(up.pu, Some(0.02));
                let l = LocusProblem::of_loop(&g);
                assert!(
                    l.crossings().unwrap().iter().all(|c| c.theta == PI),
                    "{name}"
                );
            }
            Some(pu) => assert!(rel(up.pu.unwrap(), pu) < 1e-9, "{name}"),
        }
        assert!(up.stable_below && ui.stable_below);
    }
}

#[test]
fn every_crossing_puts_a_pole_on_the_circle_and_changes_nothing_else() {
    for name in ["armax2", "arx2", "armax3", "armax4", "arx4"] {
        let g = Tf::from_model(&load_model(name)).unwrap();
        for extra in [false, true] {
            let l = if extra {
                Tf::integrator(0.01).unwrap().series(&g).unwrap()
            } else {
                g.clone()
            };
            let p = LocusProblem::of_loop(&l);
            let cs = crossings(&p.p0, &p.p1, 0.01).unwrap();
            assert!(!cs.is_empty());
            for c in &cs {
                let r = p.char_poly(c.k).roots().unwrap();
                let d = r
                    .iter()
                    .map(|z| (z.norm() - 1.0).abs())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    d < 1e-9,
                    "{name} extra={extra} K={}: closest |z| − 1 = {d}",
                    c.k
                );
                let on = r
                    .iter()
                    .map(|z| (z - c.z()).norm().min((z - c.z().conj()).norm()))
                    .fold(f64::INFINITY, f64::min);
                assert!(on < 1e-6, "{name}: pole not at e^jθ");
            }
            // The same as ultimate() on the pencil.
            let u = ultimate(&p.p0, &p.p1, 0.01).unwrap().unwrap();
            assert_eq!(u.ku, cs[0].k);
        }
    }
}

#[test]
fn stability_intervals_agree_with_a_dense_scan() {
    // The scan only checks the exact answer, it does not compute it.
    for name in ["armax2", "arx2", "armax3", "armax4", "arx4"] {
        let g = Tf::from_model(&load_model(name)).unwrap();
        for extra in [false, true] {
            let l = if extra {
                Tf::integrator(0.01).unwrap().series(&g).unwrap()
            } else {
                g.clone()
            };
            let p = LocusProblem::of_loop(&l);
            let iv = p.stable_intervals().unwrap();
            let top = p.crossings().unwrap().last().map_or(100.0, |c| c.k) * 3.0;
            for i in 1..2000 {
                let k = top * i as f64 / 2000.0;
                let inside = iv.iter().any(|v| k > v.lo && v.hi.is_none_or(|h| k < h));
                let near = p.crossings().unwrap().iter().any(|c| rel(k, c.k) < 1e-6);
                if !near {
                    assert_eq!(p.is_stable(k), inside, "{name} extra={extra} K={k}");
                }
            }
        }
    }
}
