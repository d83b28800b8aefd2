//! Delay estimation (MATLAB `delayest` style) on simulated and reference data.
#![allow(clippy::unwrap_used)]

mod ident_common;

use ident_common::*;
use softpid::ident::delay::{DelayOptions, estimate_delay};

#[test]
fn delay_is_recovered_on_simulated_armax_data_for_nk_0_to_4() {
    for nk in 0..=4 {
        for seed in 1..=3 {
            let ds = make_record_with(seed, &A_TRUE, &B_TRUE, &C_TRUE, nk, SIGMA_E);
            let d = estimate_delay(&ds, &DelayOptions::default()).unwrap();
            assert_eq!(d.nk, nk, "seed {seed}: losses {:?}", d.losses);
        }
    }
}

#[test]
fn reference_truth_has_direct_feedthrough() {
    let ds = read_tuy(&reference("ident/armax_truth_seed1.csv"), false);
    let opts = DelayOptions {
        range: Some(250..800),
        ..DelayOptions::default()
    };
    assert_eq!(estimate_delay(&ds, &opts).unwrap().nk, 0);
}

#[test]
fn finger_data_read_held_before_have_one_sample_delay() {
    let raw = read_tuy(&reference("finger/prbs_seed1.csv"), false);
    let held = read_tuy(&reference("finger/prbs_seed1.csv"), true);
    let opts = DelayOptions {
        range: Some(251..810),
        ..DelayOptions::default()
    };
    assert_eq!(estimate_delay(&raw, &opts).unwrap().nk, 0);
    assert_eq!(estimate_delay(&held, &opts).unwrap().nk, 1);
}

#[test]
fn delay_search_reports_every_candidate_loss() {
    let ds = make_record(11);
    let opts = DelayOptions {
        nk_min: 2,
        nk_max: 6,
        ..DelayOptions::default()
    };
    let d = estimate_delay(&ds, &opts).unwrap();
    assert_eq!(
        d.losses.iter().map(|l| l.0).collect::<Vec<_>>(),
        vec![2, 3, 4, 5, 6]
    );
    let best = d.losses.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert_eq!(d.nk, best.0);
}
