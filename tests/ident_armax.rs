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
    let m = ArmaxSpec { na: 2, nb: 2, nc: 1, nk: 0 }.fit_with(&ds, &est_opts()).unwrap();
    let th = m.theta();
    eprintln!("theta {th:?} std {:?} iters {:?}", m.std, m.estimation);
    for i in 0..5 {
        let z = (th[i] - THETA_TRUE[i]) / CRB_KNOWN[i];
        eprintln!("{}: est {:.6} truth {:.6} z = {z:.2}", PNAMES[i], th[i], THETA_TRUE[i]);
        assert!(z.abs() < 3.0, "{} off by {z:.2} CRB", PNAMES[i]);
    }
    let info = m.estimation.as_ref().unwrap();
    assert!(info.converged);
    let fit = criteria::scores(&m, &ds, 800..1050).unwrap().fit;
    let fit_true = criteria::scores(&truth(), &ds, 800..1050).unwrap().fit;
    eprintln!("val fit {fit:.3} true {fit_true:.3}");
    assert!((fit - fit_true).abs() < 1.0);
}
