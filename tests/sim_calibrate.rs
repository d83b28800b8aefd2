//! Grey-box calibration (docs/architecture.md §3.13): the finger's physics recovered from data
//! recorded on fingers whose truth is known (the SoMo finger with changed parameters, as the
//! served plant would be), within the tolerances of the twin-calibration issue, and the
//! held-out fit on a fresh PRBS seed.
#![allow(clippy::unwrap_used, missing_docs)]

use softpid::experiment::{Dataset, DatasetMeta, play};
use softpid::plant::{Finger, FingerDef, SimSettings};
use softpid::sim::calibrate::{
    CalibrationOptions, Param, calibrate, calibration_input, held_out_fit,
};

/// The calibration experiment (PRBS seed `seed`) recorded on the default finger changed by
/// `sets`, fresh from the straight finger as `softpid experiment` runs it.
fn record(sets: &[(&str, &str)], seed: u64) -> (FingerDef, Dataset) {
    let mut def = FingerDef::default_finger();
    for (k, v) in sets {
        def.set(k, v).unwrap();
    }
    let input = calibration_input(def.input_range().unwrap(), 27.5, 0.01, seed).unwrap();
    let mut f = Finger::new(&def, &SimSettings::default()).unwrap();
    let d = play(
        &mut f,
        &input.u,
        0.01,
        input.warmup,
        DatasetMeta::default(),
        &mut |_, _| {},
    )
    .unwrap();
    (def, d)
}

fn value(c: &softpid::sim::calibrate::Calibration, p: Param) -> f64 {
    c.params.iter().find(|f| f.param == p).unwrap().value
}

#[test]
fn the_calibration_input_stays_inside_the_range_and_crosses_it() {
    let i = calibration_input((0.0, 40.0), 27.5, 0.01, 1).unwrap();
    let (lo, hi) =
        i.u.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), u| {
                (a.min(*u), b.max(*u))
            });
    assert!(
        (lo - 4.0).abs() < 1e-12 && (hi - 34.0).abs() < 1e-12,
        "{lo}…{hi}"
    );
    assert_eq!(i.warmup, 250);
    assert!(calibration_input((0.0, 40.0), 45.0, 0.01, 1).is_err());
}

#[test]
fn a_stiffer_finger_with_more_friction_and_a_pressure_lag_is_recovered() {
    // E1 of the issue: stiffness 200 (×1.185), friction 0.5, lag 0.04 s.
    let sets = [
        ("joints.stiffness", "200"),
        ("joints.friction", "0.5"),
        ("actuation.lag", "0.04"),
    ];
    let (_, d) = record(&sets, 1);
    let c = calibrate(
        &FingerDef::default_finger(),
        &[d],
        &CalibrationOptions::default(),
    )
    .unwrap();
    let k = value(&c, Param::StiffnessScale) * 168.8;
    assert!((k - 200.0).abs() <= 0.05 * 200.0, "stiffness {k}");
    let g = value(&c, Param::Gain);
    assert!((g - 1.0).abs() <= 0.05, "gain {g}");
    let fr = value(&c, Param::Friction);
    assert!((fr - 0.5).abs() <= 0.2 * 0.5, "friction {fr}");
    let lag = value(&c, Param::Lag);
    assert!((lag - 0.04).abs() <= 0.01, "lag {lag}");
    assert!(value(&c, Param::Delay) <= 0.01, "delay");
    assert!(value(&c, Param::TipMass) <= 0.001, "tip mass");
    // Noise-free data: the residual is the model's own (far below a measurement's noise).
    assert!(c.noise_std < 0.002, "{}", c.noise_std);
    let (_, fresh) = record(&sets, 2);
    let fit = held_out_fit(&c.definition, &SimSettings::default(), &fresh).unwrap();
    assert!(fit >= 95.0, "held-out fit {fit} %");
    for f in c.params.iter().filter(|f| f.param != Param::TipMass) {
        assert!(f.std.is_some_and(|s| s.is_finite()), "{:?}", f);
    }
}

#[test]
fn a_weaker_actuator_with_damping_and_a_dead_time_is_recovered() {
    // E3 of the issue: actuation gain 0.9, viscous damping 0.001, input dead time 0.02 s.
    let sets = [
        ("actuation.gain", "0.9"),
        ("joints.viscous_damping", "0.001"),
        ("actuation.delay", "0.02"),
    ];
    let (_, d) = record(&sets, 1);
    let c = calibrate(
        &FingerDef::default_finger(),
        &[d],
        &CalibrationOptions::default(),
    )
    .unwrap();
    let k = value(&c, Param::StiffnessScale);
    assert!((k - 1.0).abs() <= 0.05, "stiffness scale {k}");
    let g = value(&c, Param::Gain);
    assert!((g - 0.9).abs() <= 0.05 * 0.9, "gain {g}");
    let delay = value(&c, Param::Delay);
    assert!((delay - 0.02).abs() <= 0.01, "delay {delay} s (±1 sample)");
    let lag = value(&c, Param::Lag);
    assert!(lag <= 0.01, "lag {lag}");
    let fr = value(&c, Param::Friction);
    assert!((fr - 0.4).abs() <= 0.2 * 0.4, "friction {fr}");
    let (_, fresh) = record(&sets, 2);
    let fit = held_out_fit(&c.definition, &SimSettings::default(), &fresh).unwrap();
    assert!(fit >= 95.0, "held-out fit {fit} %");
}

#[test]
fn too_little_data_or_no_parameter_is_refused_in_words() {
    let (_, d) = record(&[], 1);
    let mut short = d.clone();
    short.t.truncate(260);
    short.u.truncate(260);
    short.y.truncate(260);
    short
        .channels
        .iter_mut()
        .for_each(|c| c.values.truncate(260));
    let e = calibrate(
        &FingerDef::default_finger(),
        &[short],
        &CalibrationOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("too few to fit 7 parameters"), "{e}");
    let none = CalibrationOptions {
        params: Vec::new(),
        ..CalibrationOptions::default()
    };
    let e = calibrate(&FingerDef::default_finger(), &[d], &none)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no parameter to fit"), "{e}");
}
