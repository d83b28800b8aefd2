//! Validation: poles/zeros with confidence, frequency response, residual tests, fresh-data fit.
#![allow(clippy::unwrap_used)]

mod ident_common;

use ident_common::*;
use softpid::ident::validation::{self, CANCELLATION_DISTANCE};
use softpid::ident::{ArmaxSpec, ArxSpec, FitOptions, Model, Structure};

fn fitted() -> (softpid::experiment::Dataset, Model) {
    let ds = read_tuy(&reference("ident/armax_truth_seed1.csv"), false);
    let opts = FitOptions {
        range: Some(250..800),
        ..FitOptions::default()
    };
    let m = ArmaxSpec {
        na: 2,
        nb: 2,
        nc: 1,
        nk: 0,
    }
    .fit_with(&ds, &opts)
    .unwrap();
    (ds, m)
}

#[test]
fn truth_poles_are_the_roots_of_a() {
    let pz = validation::poles_zeros(&truth()).unwrap();
    assert_eq!(pz.poles.len(), 2);
    // 1 − 1.498 z⁻¹ + 0.728 z⁻²: |p|² = 0.728, Re p = 0.749.
    for p in &pz.poles {
        assert!((p.abs - 0.728f64.sqrt()).abs() < 1e-12 && (p.re - 0.749).abs() < 1e-12);
    }
    assert!((pz.zeros[0].re + 0.0053 / 0.0065).abs() < 1e-12);
    assert!((pz.noise_zeros[0].re + 0.945).abs() < 1e-12);
    assert!(pz.poles[0].std.is_none());
}

#[test]
fn fitted_pole_confidence_covers_the_true_pole() {
    let (_, m) = fitted();
    let pz = validation::poles_zeros(&m).unwrap();
    let truth = validation::poles_zeros(&truth()).unwrap();
    for (p, t) in pz.poles.iter().zip(&truth.poles) {
        let sd = p.std.unwrap();
        let d = ((p.re - t.re).powi(2) + (p.im - t.im).powi(2)).sqrt();
        assert!(sd > 0.0 && d < 3.0 * sd, "pole {p:?} truth {t:?}");
    }
}

#[test]
fn frequency_response_starts_at_the_static_gain_and_ends_at_nyquist() {
    let m = truth();
    let fr = validation::frequency_response(&m, 200);
    let gain: f64 = 0.0118 / (1.0 - 1.498 + 0.728);
    assert!((fr.mag_db[0] - 20.0 * gain.log10()).abs() < 0.01);
    assert!((fr.w[199] - std::f64::consts::PI / 0.01).abs() < 1e-9);
    assert!(fr.w.windows(2).all(|w| w[1] > w[0]));
    assert!(fr.phase_deg.windows(2).all(|p| (p[1] - p[0]).abs() < 180.0));
}

#[test]
fn true_model_residuals_are_white_and_arx1_residuals_are_not() {
    let ds = read_tuy(&reference("ident/armax_truth_seed1.csv"), false);
    let r = validation::validate(&truth(), &ds, 800..1050).unwrap();
    assert!(r.whiteness.white, "{:?}", r.whiteness);
    assert!(r.stable && r.noise_min_phase && r.cancellations.is_empty());
    assert!((r.acf.values[0] - 1.0).abs() < 1e-12);
    assert!((r.acf.bound - validation::Z99 / 248.0f64.sqrt()).abs() < 1e-12);
    let opts = FitOptions {
        range: Some(250..800),
        ..FitOptions::default()
    };
    let arx = ArxSpec {
        na: 1,
        nb: 1,
        nk: 0,
    }
    .fit_with(&ds, &opts)
    .unwrap();
    let r = validation::validate(&arx, &ds, 800..1050).unwrap();
    assert!(!r.whiteness.white, "{:?}", r.whiteness);
    assert!(r.acf.outside > 0);
}

#[test]
fn fresh_record_fit_of_the_estimate_matches_the_true_model() {
    let (_, m) = fitted();
    let fresh = read_tuy(&reference("ident/armax_truth_seed2.csv"), false);
    let r = validation::validate(&m, &fresh, 250..1050).unwrap();
    let t = validation::validate(&truth(), &fresh, 250..1050).unwrap();
    let (f, ft) = (r.scores.fit.unwrap(), t.scores.fit.unwrap());
    eprintln!("seed2 fit: estimate {f:.2} %, truth {ft:.2} %");
    assert!((f - ft).abs() < 1.5);
    assert!(r.ccf.outside <= 3, "{:?}", r.ccf.outside);
    assert_eq!(r.ccf.lags.len(), 51);
}

#[test]
fn a_common_factor_is_flagged_as_a_cancellation() {
    // A = (1 − 0.5q⁻¹)(1 − 0.9q⁻¹), B = 0.1(1 − 0.52q⁻¹): pole 0.5 vs zero 0.52.
    let m = Model::from_polynomials(
        Structure::Arx,
        0.01,
        1,
        vec![1.0, -1.4, 0.45],
        vec![0.1, -0.052],
        vec![1.0],
    )
    .unwrap();
    let pz = validation::poles_zeros(&m).unwrap();
    let c = validation::cancellations(&pz, CANCELLATION_DISTANCE);
    assert_eq!(c.len(), 1);
    assert!((c[0].distance - 0.02).abs() < 1e-9);
}
