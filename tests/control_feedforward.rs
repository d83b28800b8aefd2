//! The reference feed-forward (two-degree-of-freedom PID) and the robust MIGO designs:
//! the inverse static map round trip on the SoMo finger's map and on a synthetic nonlinear
//! one, the 2-DOF loop on an identified model as plant against its linear prediction, and
//! the MIGO gains against their Ms bound.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use softpid::control::feedforward::{FeedForward, InverseMap};
use softpid::control::migo::migo;
use softpid::control::robust::robust_check;
use softpid::control::{Pid, PidConfig, Tf};
use softpid::plant::FingerDef;
use softpid::plant::chain::Chain;
use softpid::sim::reference::{Reference, Scenario};
use softpid::sim::{FingerSetup, simulate_model};

#[test]
fn the_somo_finger_map_inverse_round_trips_to_1e_6_cm_over_the_whole_map() {
    let setup = FingerSetup::new(FingerDef::default_finger());
    let ff = setup.feed_forward().unwrap();
    let chain = Chain::new(&setup.def).unwrap();
    let (lo, hi) = ff.map.range();
    assert!(hi - lo > 1.5, "the map spans {lo}..{hi} cm");
    let mut worst = 0.0_f64;
    for i in 0..=400 {
        let v = lo + (hi - lo) * f64::from(i) / 400.0;
        let u = ff.map.eval(v);
        let back = chain.delta_r(&chain.equilibrium(u).unwrap());
        worst = worst.max((back - v).abs());
    }
    assert!(worst <= 1e-6, "|ΔR(map⁻¹(v)) − v| up to {worst:e} cm");
    // The Coulomb term is the SoMo joints' friction bound over the actuation gain.
    assert!((ff.coulomb - 0.4).abs() < 1e-12, "u_c = {}", ff.coulomb);
}

#[test]
fn a_synthetic_monotone_nonlinear_map_inverse_round_trips_to_1e_6() {
    // Saturating: the slope falls 3.8-fold over the range (0.067 to 0.018 cm per unit), at
    // the finger's node count.
    let m = |u: f64| 2.0 * (1.0 - (-u / 30.0).exp());
    let map = InverseMap::from_map(0.0, 40.0, softpid::sim::evaluate::FF_NODES, |u| {
        Ok::<_, std::convert::Infallible>(m(u))
    })
    .unwrap();
    let (lo, hi) = map.range();
    let mut worst = 0.0_f64;
    for i in 0..=1000 {
        let v = lo + (hi - lo) * f64::from(i) / 1000.0;
        worst = worst.max((m(map.eval(v)) - v).abs());
    }
    assert!(worst <= 1e-6, "round trip error {worst:e}");
    // A map that is not increasing is refused with the field named.
    let err =
        InverseMap::from_map(0.0, 40.0, 41, |u| Ok::<_, std::convert::Infallible>(-u)).unwrap_err();
    assert!(err.to_string().contains("feed_forward.map"), "{err}");
}

#[test]
fn feed_forward_on_a_model_as_plant_tracks_the_ramp_exactly_as_the_linear_2dof_loop_predicts() {
    let model = common::closedloop_model("armax2");
    let g = Tf::from_model(&model).unwrap();
    let gain = g.dc_gain().unwrap();
    let (u0, y0) = (27.5, 1.2712);
    // The model's own static map, linear: v = y0 + G(1)·(u − u0), inverted exactly.
    let ff = FeedForward {
        map: InverseMap::from_map(0.0, 60.0, 7, |u| {
            Ok::<_, std::convert::Infallible>(y0 + gain * (u - u0))
        })
        .unwrap(),
        coulomb: 0.0,
        rate_limit: 1e6,
    };
    let cfg = PidConfig {
        feed_forward: Some(ff),
        ..PidConfig::new(0.5, 20.0, 0.0, model.ts)
    };
    let pid = Pid::new(cfg.clone()).unwrap();
    let sc = Scenario::plain(Reference::thesis_ramp(y0));
    let run = simulate_model(&model, u0, y0, &pid, &sc).unwrap();
    // Linear prediction: e = (1 − G·F)/(1 + C·G)·(r − y0), F = 1/G(1).
    let c = Pid::new(PidConfig::new(0.5, 20.0, 0.0, model.ts))
        .unwrap()
        .tf()
        .unwrap();
    let l = c.series(&g).unwrap();
    let sens = Tf::new(l.den().clone(), l.den() + l.num(), model.ts).unwrap();
    let pre = Tf::new(
        g.den() - &g.num().scale(1.0 / gain),
        g.den().clone(),
        model.ts,
    )
    .unwrap();
    let r: Vec<f64> = sc.samples(model.ts).iter().map(|r| r - y0).collect();
    let e = pre.series(&sens).unwrap().simulate(&r).unwrap();
    assert_eq!(run.trace.samples.len(), e.len());
    let worst = run
        .trace
        .samples
        .iter()
        .zip(&e)
        .fold(0.0_f64, |m, (s, p)| m.max((s.e - p).abs()));
    assert!(
        worst <= 1e-9,
        "simulated vs predicted 2-DOF error differ by {worst:e} cm"
    );
    // And the feed-forward does its job: the ramp error is far below the 1-DOF loop's.
    let one_dof = simulate_model(
        &model,
        u0,
        y0,
        &Pid::new(PidConfig::new(0.5, 20.0, 0.0, model.ts)).unwrap(),
        &sc,
    )
    .unwrap();
    assert!(run.metrics.after_first_flip.rmse < 0.2 * one_dof.metrics.after_first_flip.rmse);
}

#[test]
fn migo_gains_meet_the_ms_bound_on_every_model_and_more_integral_gain_would_not() {
    let models: Vec<Tf> = ["armax2", "armax3", "armax4"]
        .iter()
        .map(|n| Tf::from_model(&common::closedloop_model(n)).unwrap())
        .collect();
    let ts = common::closedloop_model("armax3").ts;
    for derivative in [false, true] {
        let template = PidConfig::new(0.0, 0.0, 0.0, ts);
        let g = migo(&template, &models, 1.4, derivative).unwrap();
        assert!(g.ki > 0.0 && (derivative || g.kd == 0.0), "{g:?}");
        let ms = |ki: f64| {
            let pid = Pid::new(PidConfig::new(g.kp, ki, g.kd, ts)).unwrap();
            robust_check(&pid, &models).unwrap().worst_ms
        };
        let at = ms(g.ki).unwrap();
        assert!(at <= 1.4 + 1e-9, "Ms {at} over the bound");
        assert!(at >= 1.39, "the bound is active at the optimum: Ms {at}");
        assert!(
            ms(1.05 * g.ki).is_none_or(|m| m > 1.4),
            "5 % more ki still meets the bound"
        );
    }
}

#[test]
fn a_reference_step_is_fed_forward_as_a_ramp_at_the_rate_limit_with_the_coulomb_term() {
    // Pure feed-forward (no feedback gains): u_k = m⁻¹(ρ_k) + u_c·sign(Δρ), m(u) = 0.05·u.
    let ff = FeedForward {
        map: InverseMap::from_map(0.0, 40.0, 5, |u| {
            Ok::<_, std::convert::Infallible>(0.05 * u)
        })
        .unwrap(),
        coulomb: 0.4,
        rate_limit: 0.5,
    };
    let ts = 0.01;
    let mut pid = Pid::new(PidConfig {
        feed_forward: Some(ff),
        ..PidConfig::new(0.0, 0.0, 0.0, ts)
    })
    .unwrap();
    pid.reset_bumpless_at(20.0, 1.0, 0.0);
    // At rest at r₀ = 1.0 cm: exactly u₀ (the map gives 20, no direction).
    assert!((pid.step(1.0, 1.0) - 20.0).abs() < 1e-12);
    // A 0.25 cm step: ρ rises 0.005 cm per sample for 50 samples, then holds.
    let u: Vec<f64> = (0..60).map(|_| pid.step(1.25, 1.0)).collect();
    for (k, uk) in u.iter().enumerate().take(50) {
        let rho = 1.0 + 0.005 * (k + 1) as f64;
        assert!((uk - (rho / 0.05 + 0.4)).abs() < 1e-9, "sample {k}: {uk}");
    }
    assert!(
        (u[55] - 25.0).abs() < 1e-9,
        "held at the new reference: {}",
        u[55]
    );
    // A bad table is refused by the controller with the field named.
    let bad = FeedForward {
        map: InverseMap {
            v: vec![0.0, 0.0],
            u: vec![0.0, 1.0],
            slope: vec![1.0, 1.0],
        },
        coulomb: 0.0,
        rate_limit: 0.5,
    };
    let err = Pid::new(PidConfig {
        feed_forward: Some(bad),
        ..PidConfig::new(1.0, 1.0, 0.0, ts)
    })
    .unwrap_err();
    assert!(err.to_string().contains("feed_forward.map.v"), "{err}");
}
