//! Discrete transfer functions: conversion from a model (z and q⁻¹ forms, the delay nk),
//! interconnections, minimal realisation and simulation.
#![allow(clippy::unwrap_used)]

mod control_common;

use control_common::{anchor_plant, load_model};
use softpid::control::{C64, ControlError, Poly, Tf};
use softpid::ident::{Model, Structure};

fn close(a: C64, b: C64, tol: f64) -> bool {
    (a - b).norm() <= tol * (1.0 + b.norm())
}

#[test]
fn model_with_delay_becomes_a_ratio_in_z() {
    let ts = 0.01;
    // nk = 1: 0.1 q⁻¹ / (1 − 0.9 q⁻¹) = 0.1/(z − 0.9)
    let m = Model::from_polynomials(Structure::Arx, ts, 1, vec![1.0, -0.9], vec![0.1], vec![1.0])
        .unwrap();
    let g = Tf::from_model(&m).unwrap();
    assert_eq!(g.num().coeffs(), &[0.1]);
    assert_eq!(g.den().coeffs(), &[-0.9, 1.0]);
    // nk = 2: 0.1/(z(z − 0.9))
    let m2 = Model::from_polynomials(Structure::Arx, ts, 2, vec![1.0, -0.9], vec![0.1], vec![1.0])
        .unwrap();
    let g2 = Tf::from_model(&m2).unwrap();
    assert_eq!(g2.num().coeffs(), &[0.1]);
    assert_eq!(g2.den().coeffs(), &[0.0, -0.9, 1.0]);
    // nk = 0, nb = 2: (0.2 + 0.1 q⁻¹)/(1 − 0.9 q⁻¹) = (0.2z + 0.1)/(z − 0.9)
    let m0 = Model::from_polynomials(
        Structure::Arx,
        ts,
        0,
        vec![1.0, -0.9],
        vec![0.2, 0.1],
        vec![1.0],
    )
    .unwrap();
    let g0 = Tf::from_model(&m0).unwrap();
    assert_eq!(g0.num().coeffs(), &[0.1, 0.2]);
    assert_eq!(g0.relative_degree(), 0);
    assert_eq!(g.relative_degree(), 1);
    assert_eq!(g2.relative_degree(), 2);
}

#[test]
fn simulation_equals_the_models_own_difference_equation() {
    // A y = q⁻ⁿᵏ B u written out by hand for the ARMAX(2) reference model (nk = 1).
    let m = load_model("armax2");
    let g = Tf::from_model(&m).unwrap();
    let u: Vec<f64> = (0..300).map(|k| ((k * 7919) % 13) as f64 - 6.0).collect();
    let y = g.simulate(&u).unwrap();
    let mut yr = vec![0.0; u.len()];
    for k in 0..u.len() {
        let mut acc = 0.0;
        for (i, ai) in m.a.iter().enumerate().skip(1) {
            if k >= i {
                acc -= ai * yr[k - i];
            }
        }
        for (j, bj) in m.b.iter().enumerate() {
            if k >= j + m.nk {
                acc += bj * u[k - j - m.nk];
            }
        }
        yr[k] = acc;
    }
    for (a, b) in y.iter().zip(&yr) {
        assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()));
    }
    // nk = 1: y_0 does not depend on u_0.
    assert_eq!(y[0], 0.0);
}

#[test]
fn interconnections_evaluate_as_their_formulas() {
    let g = anchor_plant();
    let h = Tf::new(Poly::new(vec![0.3, 1.0]), Poly::new(vec![-0.2, 1.0]), 0.01).unwrap();
    let s = g.series(&h).unwrap();
    let p = g.parallel(&h).unwrap();
    let f = g.feedback(&h).unwrap();
    let t = g.unity_feedback().unwrap();
    let sens = g.sensitivity().unwrap();
    for z in [
        C64::new(0.3, 0.8),
        C64::new(-1.0, 0.0),
        C64::from_polar(1.0, 0.7),
    ] {
        let (gz, hz) = (g.eval(z), h.eval(z));
        assert!(close(s.eval(z), gz * hz, 1e-12));
        assert!(close(p.eval(z), gz + hz, 1e-12));
        assert!(close(f.eval(z), gz / (1.0 + gz * hz), 1e-12));
        assert!(close(t.eval(z), gz / (1.0 + gz), 1e-12));
        assert!(close(sens.eval(z), 1.0 / (1.0 + gz), 1e-12));
    }
    // Frequency response is the evaluation at e^{jω·ts}.
    let w = 12.5;
    assert_eq!(g.freq_response(w), g.eval(C64::from_polar(1.0, w * 0.01)));
    // DC gain of the anchor plant: (0.9536 − 0.1331)e-3 / (1 − 1.8962 + 0.9734).
    let dc = (0.9536e-3 - 0.1331e-3) / (1.0 - 1.8962 + 0.9734);
    assert!((g.dc_gain().unwrap() - dc).abs() < 1e-13);
    assert!(Tf::integrator(0.01).unwrap().dc_gain().is_none());
}

#[test]
fn mismatched_sample_times_and_zero_denominators_are_errors() {
    let a = Tf::gain(1.0, 0.01).unwrap();
    let b = Tf::gain(1.0, 0.02).unwrap();
    assert!(matches!(
        a.series(&b),
        Err(ControlError::SampleTimeMismatch(..))
    ));
    assert!(matches!(
        Tf::new(Poly::constant(1.0), Poly::zero(), 0.01),
        Err(ControlError::ZeroDenominator)
    ));
    assert!(matches!(
        Tf::gain(1.0, -1.0),
        Err(ControlError::BadSampleTime(_))
    ));
    // Improper transfer functions exist but cannot be simulated.
    let d = Tf::new(Poly::new(vec![-1.0, 1.0]), Poly::constant(0.01), 0.01).unwrap();
    assert!(matches!(
        d.simulate(&[1.0]),
        Err(ControlError::Improper { .. })
    ));
}

#[test]
fn minreal_cancels_a_common_factor_within_tolerance_only() {
    let g = anchor_plant();
    // G·(z − 0.5)/(z − 0.5 − 1e-12): cancels at tol 1e-9, not at 1e-14.
    let f = Tf::new(
        Poly::new(vec![-0.5, 1.0]),
        Poly::new(vec![-0.5 - 1e-12, 1.0]),
        0.01,
    )
    .unwrap();
    let gf = g.series(&f).unwrap();
    let m = gf.minreal(1e-9).unwrap();
    assert_eq!(m.den().degree(), 2);
    assert_eq!(m.num().degree(), 1);
    for z in [C64::new(0.2, 0.4), C64::from_polar(1.0, 2.0)] {
        assert!(close(m.eval(z), g.eval(z), 1e-9));
    }
    assert_eq!(gf.minreal(1e-14).unwrap().den().degree(), 3);
    // A complex pair cancels as one quadratic factor.
    let q = Poly::new(vec![0.5, -1.0, 1.0]);
    let gq = Tf::new(g.num() * &q, g.den() * &q, 0.01).unwrap();
    let mq = gq.minreal(1e-9).unwrap();
    assert_eq!(mq.den().degree(), 2);
    assert!(close(
        mq.eval(C64::new(0.1, 0.3)),
        g.eval(C64::new(0.1, 0.3)),
        1e-10
    ));
}

#[test]
fn series_expansion_equals_impulse_response() {
    let g = anchor_plant().unity_feedback().unwrap();
    let h = g.impulse(200).unwrap();
    let s = g.series_expansion(200).unwrap();
    for (a, b) in h.iter().zip(&s) {
        assert!((a - b).abs() < 1e-14);
    }
    // The first Markov parameter of a strictly proper G is zero.
    assert_eq!(anchor_plant().series_expansion(2).unwrap()[0], 0.0);
}
