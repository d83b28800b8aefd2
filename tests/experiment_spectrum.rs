//! Excitation spectrum, statistics and design checks.
#![allow(clippy::unwrap_used)]

use softpid::experiment::{
    CheckParams, DesignWarning, PrbsDesign, PrbsKind, check_design, fft_in_place, input_stats,
    welch,
};

#[test]
fn fft_matches_a_direct_dft() {
    let n = 64;
    let x: Vec<f64> = (0..n)
        .map(|k| ((k * 7 % 13) as f64).sin() + 0.1 * k as f64)
        .collect();
    let (mut re, mut im) = (x.clone(), vec![0.0; n]);
    fft_in_place(&mut re, &mut im);
    for j in 0..n {
        let (mut dr, mut di) = (0.0, 0.0);
        for (k, v) in x.iter().enumerate() {
            let a = -2.0 * std::f64::consts::PI * (j * k) as f64 / n as f64;
            dr += v * a.cos();
            di += v * a.sin();
        }
        assert!(
            (re[j] - dr).abs() < 1e-10 && (im[j] - di).abs() < 1e-10,
            "bin {j}"
        );
    }
}

#[test]
fn welch_of_white_noise_like_sequence_satisfies_parseval() {
    let d = PrbsDesign {
        hold: 0.01,
        duration: 40.0,
        ..PrbsDesign::default()
    };
    let u = d.excitation().unwrap();
    let s = welch(&u, d.ts, Some(128)).unwrap();
    let var = input_stats(&u, d.ts).unwrap().std.powi(2);
    assert!(
        (s.total_power() / var - 1.0).abs() < 0.05,
        "{} vs {var}",
        s.total_power()
    );
    assert_eq!(s.freq_hz.len(), 65);
    assert!((s.freq_hz[64] - 50.0).abs() < 1e-12, "up to Nyquist");
}

#[test]
fn random_binary_spectrum_has_its_first_null_at_one_over_hold() {
    let d = PrbsDesign {
        duration: 200.0,
        ..PrbsDesign::default()
    };
    let s = d.spectrum().unwrap();
    let low = s.psd_at(1.0).unwrap();
    let null = s.psd_at(10.0).unwrap();
    let db = 10.0 * (low / null).log10();
    assert!(db > 15.0, "null only {db:.1} dB below 1 Hz");
    // Expected ratio at the mode frequency 6.25 Hz: sinc²(π·0.625) = −6.5 dB.
    let mode = 10.0 * (s.psd_at(6.25).unwrap() / s.psd_at(0.5).unwrap()).log10();
    assert!((mode + 6.5).abs() < 2.0, "{mode:.2} dB");
}

#[test]
fn thesis_design_statistics() {
    let s = PrbsDesign::default().stats().unwrap();
    assert_eq!(s.samples, 800);
    assert!(s.switches >= 20, "{}", s.switches);
    assert!(s.high_fraction > 0.3 && s.high_fraction < 0.7);
    assert_eq!(s.longest_run % 10, 0, "runs are whole holds");
    assert!((s.longest_run_s - s.longest_run as f64 * 0.01).abs() < 1e-12);
    assert!(s.min == 25.0 && s.max == 30.0);
}

#[test]
fn mls_balance_shows_in_the_statistics() {
    let d = PrbsDesign::mls(7, 0.05, 25.0, 30.0);
    let s = d.stats().unwrap();
    assert!((s.high_fraction - 64.0 / 127.0).abs() < 1e-12);
    // 2^(n-1) runs per period → 2^(n-1) − 1 switches inside one period (n = 7: 64 runs).
    assert_eq!(s.switches, 63);
    assert_eq!(s.longest_run, 7 * 5, "the longest MLS run is n clocks");
}

fn finger_params() -> CheckParams {
    CheckParams {
        timescale_s: Some(0.16),
        model_order: Some(10),
        input_range: Some((0.0, 40.0)),
    }
}

#[test]
fn thesis_design_does_not_warn_on_the_finger() {
    assert_eq!(
        check_design(&PrbsDesign::default(), &finger_params()).unwrap(),
        vec![]
    );
}

#[test]
fn hold_far_from_the_time_scale_warns() {
    let p = finger_params();
    let long = PrbsDesign {
        hold: 0.2,
        ..PrbsDesign::default()
    };
    assert!(matches!(
        check_design(&long, &p).unwrap()[..],
        [DesignWarning::HoldTooLong { .. }]
    ));
    let short = PrbsDesign {
        hold: 0.005,
        ts: 0.001,
        ..PrbsDesign::default()
    };
    let w = check_design(&short, &p).unwrap();
    assert!(
        matches!(w[..], [DesignWarning::HoldTooShort { .. }]),
        "{w:?}"
    );
    assert!(w[0].to_string().contains("short"));
    // 0.12 s ≤ 0.75 · 0.16 s: still fine.
    let edge = PrbsDesign {
        hold: 0.12,
        ..PrbsDesign::default()
    };
    assert!(check_design(&edge, &p).unwrap().is_empty());
}

#[test]
fn short_sequence_warns_for_a_high_order() {
    let d = PrbsDesign {
        duration: 1.0,
        ..PrbsDesign::default()
    };
    let w = check_design(&d, &finger_params()).unwrap();
    assert!(
        w.iter().any(|w| matches!(
            w,
            DesignWarning::TooFewSwitches {
                needed: 20,
                order: 10,
                ..
            }
        )),
        "{w:?}"
    );
    assert!(
        w.iter().any(|w| matches!(
            w,
            DesignWarning::TooFewSamples {
                samples: 100,
                needed: 300,
                ..
            }
        )),
        "{w:?}"
    );
    let low_order = CheckParams {
        model_order: Some(2),
        ..finger_params()
    };
    assert!(check_design(&d, &low_order).unwrap().is_empty());
}

#[test]
fn levels_outside_the_actuator_range_warn() {
    let d = PrbsDesign {
        low: -5.0,
        high: 45.0,
        ..PrbsDesign::default()
    };
    let w = check_design(&d, &finger_params()).unwrap();
    let fields: Vec<&str> = w
        .iter()
        .filter_map(|w| match w {
            DesignWarning::LevelOutOfRange { field, .. } => Some(*field),
            _ => None,
        })
        .collect();
    assert_eq!(fields, vec!["low", "high"]);
    assert!(
        w[0].to_string()
            .contains("outside the actuator range [0, 40]")
    );
}

#[test]
fn partial_mls_period_warns() {
    let d = PrbsDesign {
        duration: 8.0,
        kind: PrbsKind::Mls { register_length: 7 },
        ..PrbsDesign::default()
    };
    let w = check_design(&d, &CheckParams::default()).unwrap();
    assert!(
        matches!(w[..], [DesignWarning::PartialMlsPeriod { .. }]),
        "{w:?}"
    );
    assert!(
        check_design(
            &PrbsDesign::mls(7, 0.1, 25.0, 30.0),
            &CheckParams::default()
        )
        .unwrap()
        .is_empty()
    );
}
