//! ARMAX by prediction error against the reference truth and its Cramér–Rao bound.
#![allow(clippy::unwrap_used)]

mod ident_common;

use ident_common::*;
use softpid::ident::{ArmaxSpec, FitOptions, criteria};

fn est_opts() -> FitOptions {
    FitOptions {
        range: Some(250..800),
        ..FitOptions::default()
    }
}

#[test]
fn armax_recovers_reference_truth_within_3_crb() {
    let ds = read_tuy(&reference("ident/armax_truth_seed1.csv"), false);
    let m = ArmaxSpec {
        na: 2,
        nb: 2,
        nc: 1,
        nk: 0,
    }
    .fit_with(&ds, &est_opts())
    .unwrap();
    let th = m.theta();
    eprintln!("theta {th:?} std {:?} iters {:?}", m.std, m.estimation);
    for i in 0..5 {
        let z = (th[i] - THETA_TRUE[i]) / CRB_KNOWN[i];
        eprintln!(
            "{}: est {:.6} truth {:.6} z = {z:.2}",
            PNAMES[i], th[i], THETA_TRUE[i]
        );
        assert!(z.abs() < 3.0, "{} off by {z:.2} CRB", PNAMES[i]);
    }
    let info = m.estimation.as_ref().unwrap();
    assert!(info.converged);
    let fit = criteria::scores(&m, &ds, 800..1050).unwrap().fit.unwrap();
    let fit_true = criteria::scores(&truth(), &ds, 800..1050)
        .unwrap()
        .fit
        .unwrap();
    eprintln!("val fit {fit:.3} true {fit_true:.3}");
    assert!((fit - fit_true).abs() < 1.0);
}

/// RMSE/CRB per parameter over seeded records; returns (ratios, failures, bias/CRB).
fn monte_carlo(seeds: std::ops::Range<u64>, detrend: bool) -> ([f64; 5], usize, [f64; 5]) {
    let crb = if detrend { CRB_UNKNOWN } else { CRB_KNOWN };
    let mut se = [0.0; 5];
    let mut bias = [0.0; 5];
    let mut ok = 0usize;
    let mut failures = 0;
    for seed in seeds {
        let ds = make_record(seed);
        let opts = FitOptions {
            detrend,
            ..est_opts()
        };
        match (ArmaxSpec {
            na: 2,
            nb: 2,
            nc: 1,
            nk: 0,
        })
        .fit_with(&ds, &opts)
        {
            Ok(m) if m.estimation.as_ref().unwrap().converged => {
                let th = m.theta();
                for i in 0..5 {
                    let d = th[i] - THETA_TRUE[i];
                    se[i] += d * d;
                    bias[i] += d;
                }
                ok += 1;
            }
            _ => failures += 1,
        }
    }
    let mut ratio = [0.0; 5];
    for i in 0..5 {
        ratio[i] = (se[i] / ok as f64).sqrt() / crb[i];
        bias[i] /= ok as f64 * crb[i];
    }
    (ratio, failures, bias)
}

#[test]
fn armax_monte_carlo_rmse_is_within_15_percent_of_crb_with_zero_failures() {
    let (ratio, failures, bias) = monte_carlo(1..201, false);
    for i in 0..5 {
        eprintln!(
            "raw {}: RMSE/CRB = {:.3}, bias/CRB = {:+.3}",
            PNAMES[i], ratio[i], bias[i]
        );
    }
    assert_eq!(failures, 0);
    for i in 0..5 {
        assert!(ratio[i] <= 1.15, "{} RMSE/CRB = {:.3}", PNAMES[i], ratio[i]);
    }
}

#[test]
fn armax_monte_carlo_on_detrended_data_is_within_15_percent_of_the_unknown_offset_crb() {
    let (ratio, failures, bias) = monte_carlo(1..201, true);
    for i in 0..5 {
        eprintln!(
            "detrended {}: RMSE/CRB = {:.3}, bias/CRB = {:+.3}",
            PNAMES[i], ratio[i], bias[i]
        );
    }
    assert_eq!(failures, 0);
    for i in 0..5 {
        assert!(ratio[i] <= 1.15, "{} RMSE/CRB = {:.3}", PNAMES[i], ratio[i]);
    }
}
