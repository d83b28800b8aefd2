//! Optimising tuner and robust check on the identified finger models.
#![allow(clippy::unwrap_used)]

mod control_common;

use control_common::load_model;
use nalgebra::DMatrix;
use softpid::control::analysis::LoopAnalysis;
use softpid::control::optimise::{OptimiseOptions, optimise, tradeoff};
use softpid::control::response::{closed_loop_response, thesis_ramp, tracking_metrics};
use softpid::control::robust::{draw_models, robust_check};
use softpid::control::ultimate::ultimate_p_only;
use softpid::control::{Pid, PidConfig, Tf, TuningRule};

fn zn_thesis(name: &str) -> (Tf, Pid) {
    let g = Tf::from_model(&load_model(name)).unwrap();
    let u = ultimate_p_only(&g, true).unwrap().unwrap();
    let zn = TuningRule::ZnPid.gains(u.ku, u.pu.unwrap()).unwrap();
    (
        g,
        Pid::new(PidConfig::thesis(zn.kp, zn.ki, zn.kd, 0.01)).unwrap(),
    )
}

#[test]
fn optimiser_beats_ziegler_nichols_at_the_same_ms() {
    let (g, zn) = zn_thesis("armax2");
    let l = zn.tf().unwrap().series(&g).unwrap();
    let an = LoopAnalysis::new(&l).unwrap();
    let ms_zn = an.margins.ms.unwrap();
    let r = thesis_ramp(0.01);
    let rmse_zn = tracking_metrics(&r, &closed_loop_response(&l, &r).unwrap()).rmse;
    // tests/data/reference/README.md: ZN on its model 0.00580 cm.
    assert!((rmse_zn - 0.00580).abs() < 5e-6, "{rmse_zn}");
    let res = optimise(&zn, &g, zn.gains(), &OptimiseOptions::new(ms_zn)).unwrap();
    assert!(
        res.rmse < 0.9 * rmse_zn,
        "optimised {} vs ZN {rmse_zn}",
        res.rmse
    );
    assert!(res.ms <= ms_zn * (1.0 + 1e-9));
    // Re-check the result independently.
    let lo = zn
        .with_gains(res.gains)
        .unwrap()
        .tf()
        .unwrap()
        .series(&g)
        .unwrap();
    let ao = LoopAnalysis::new(&lo).unwrap();
    assert!(ao.stable && ao.margins.ms.unwrap() <= ms_zn * (1.0 + 1e-9));
    let rmse = tracking_metrics(&r, &closed_loop_response(&lo, &r).unwrap()).rmse;
    assert!((rmse - res.rmse).abs() < 1e-15);
}

#[test]
fn tradeoff_curve_respects_each_bound() {
    let (g, zn) = zn_thesis("armax2");
    let opt = OptimiseOptions {
        max_iter: 80,
        ..OptimiseOptions::new(2.0)
    };
    let curve = tradeoff(&zn, &g, zn.gains().scaled(0.5), &[1.6, 2.0], &opt);
    assert_eq!(curve.len(), 2);
    for (bound, res) in &curve {
        let res = res.as_ref().unwrap();
        assert!(res.ms <= bound * (1.0 + 1e-9));
    }
    // A looser bound never ends worse here (the loose search starts from the same point).
    assert!(curve[1].1.unwrap().rmse <= curve[0].1.unwrap().rmse * 1.05);
}

#[test]
fn zn_pi_designed_on_arx2_is_unstable_on_every_other_identified_model() {
    // tests/data/reference/README.md: a single-model design is not enough.
    let g = Tf::from_model(&load_model("arx2")).unwrap();
    let u = ultimate_p_only(&g, false).unwrap().unwrap();
    let pi = TuningRule::ZnPi.gains(u.ku, u.pu.unwrap()).unwrap();
    let pid = Pid::new(PidConfig::new(pi.kp, pi.ki, 0.0, 0.01)).unwrap();
    let own = robust_check(&pid, &[g]).unwrap();
    assert_eq!(own.n_stable, 1);
    let others: Vec<Tf> = ["armax2", "armax3", "armax4", "arx4"]
        .iter()
        .map(|n| Tf::from_model(&load_model(n)).unwrap())
        .collect();
    let rep = robust_check(&pid, &others).unwrap();
    assert_eq!(rep.n_models, 4);
    assert_eq!(rep.fraction_stable, 0.0);
    assert_eq!(rep.worst_ms, None);
}

#[test]
fn covariance_draws_are_seeded_and_small_spread_keeps_the_design_stable() {
    let m = load_model("armax2");
    let (_, zn) = zn_thesis("armax2");
    let cov = DMatrix::from_diagonal_element(4, 4, 1e-8);
    let a = draw_models(&m, &cov, 20, 7).unwrap();
    let b = draw_models(&m, &cov, 20, 7).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, draw_models(&m, &cov, 20, 8).unwrap());
    let rep = robust_check(&zn, &a).unwrap();
    assert_eq!(rep.fraction_stable, 1.0);
    assert!(rep.worst_ms.unwrap() > 2.0 && rep.worst_ms.unwrap() < 2.6);
    assert!(draw_models(&m, &DMatrix::zeros(2, 2), 1, 1).is_err());
}

#[test]
fn robust_optimisation_keeps_every_model_of_the_set_within_the_bound() {
    // Worst case over the other ARMAX models as the constraint (issue 4, robust tuning).
    let (g, zn) = zn_thesis("armax2");
    let set: Vec<Tf> = ["armax3", "armax4"]
        .iter()
        .map(|n| Tf::from_model(&load_model(n)).unwrap())
        .collect();
    let bound = 3.0;
    let opt = OptimiseOptions {
        robust_set: set.clone(),
        max_iter: 120,
        ..OptimiseOptions::new(bound)
    };
    let res = optimise(&zn, &g, zn.gains().scaled(0.5), &opt).unwrap();
    let pid = zn.with_gains(res.gains).unwrap();
    let rep = robust_check(&pid, &set).unwrap();
    assert_eq!(rep.fraction_stable, 1.0);
    assert!(rep.worst_ms.unwrap() <= bound * (1.0 + 1e-9));
    assert!(res.ms <= bound * (1.0 + 1e-9));
}
