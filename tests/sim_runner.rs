//! The closed-loop runner: the loop simulated is the loop analysed (model as plant equals
//! T = CG/(1+CG) to 1e-9), streaming is deterministic whatever the chunking, bumpless start,
//! divergence stops with a time and never yields NaN, anti-windup under tight limits.
#![allow(clippy::unwrap_used, missing_docs)]

mod sim_common;

use sim_common::{model, rel};
use softpid::control::response::closed_loop_response;
use softpid::control::{AntiWindup, Pid, PidConfig, Tf};
use softpid::plant::{FingerDef, Plant};
use softpid::sim::ModelPlant;
use softpid::sim::candidates::{baseline_config, zn_pid_extra};
use softpid::sim::{
    ClosedLoop, DivergenceReason, FingerSetup, LoopOptions, Reference, RunOutcome, Scenario,
    run_loop, simulate_model,
};

const U0: f64 = 27.5;
const Y0: f64 = 1.2712;

fn thesis_pid(name: &str) -> Pid {
    let m = model(name);
    let g = zn_pid_extra(&m, name).unwrap();
    Pid::new(PidConfig::thesis(g.kp, g.ki, g.kd, m.ts)).unwrap()
}

/// y − y0 of the loop on the model as plant against the transfer-function prediction.
fn max_deviation_from_tf(name: &str, pid: &Pid, r: &[f64]) -> f64 {
    let m = model(name);
    let plant = ModelPlant::new(&m, U0, Y0).unwrap();
    let trace = run_loop(
        plant,
        pid.clone(),
        r.to_vec(),
        LoopOptions::new(m.ts, U0, pid),
    )
    .unwrap();
    assert_eq!(trace.status, RunOutcome::Finished);
    let l = pid
        .tf()
        .unwrap()
        .series(&Tf::from_model(&m).unwrap())
        .unwrap();
    let dr: Vec<f64> = r.iter().map(|v| v - Y0).collect();
    let pred = closed_loop_response(&l, &dr).unwrap();
    trace
        .samples
        .iter()
        .zip(&pred)
        .map(|(s, p)| (s.y - Y0 - p).abs())
        .fold(0.0, f64::max)
}

#[test]
fn model_as_plant_trace_equals_the_transfer_function_prediction() {
    let r = Scenario::thesis(Y0).samples(0.01);
    for name in ["armax2", "armax3", "armax4"] {
        let d = max_deviation_from_tf(name, &thesis_pid(name), &r);
        assert!(d < 1e-9, "{name}: {d}");
    }
    // The type-1 baseline (PI, no extra integrator) on its ARX model.
    let arx = model("arx2");
    let pi = Pid::new(baseline_config(&arx, "arx2").unwrap()).unwrap();
    let d = max_deviation_from_tf("arx2", &pi, &r);
    assert!(d < 1e-9, "baseline: {d}");
}

#[test]
fn model_plant_with_two_samples_delay_matches_too() {
    let mut m = model("arx2");
    m.nk = 2;
    let pid = Pid::new(PidConfig::new(2.0, 20.0, 0.0, 0.01)).unwrap();
    let plant = ModelPlant::new(&m, U0, Y0).unwrap();
    let r = Reference::default_step(Y0, 0.1).samples(0.01);
    let trace = run_loop(
        plant,
        pid.clone(),
        r.clone(),
        LoopOptions::new(0.01, U0, &pid),
    )
    .unwrap();
    let l = pid
        .tf()
        .unwrap()
        .series(&Tf::from_model(&m).unwrap())
        .unwrap();
    let dr: Vec<f64> = r.iter().map(|v| v - Y0).collect();
    let pred = closed_loop_response(&l, &dr).unwrap();
    for (s, p) in trace.samples.iter().zip(&pred) {
        assert!((s.y - Y0 - p).abs() < 1e-9);
    }
}

#[test]
fn model_plant_rejects_direct_feedthrough() {
    let mut m = model("arx2");
    m.nk = 0;
    assert!(ModelPlant::new(&m, U0, Y0).is_err());
}

#[test]
fn streaming_in_any_chunks_gives_the_same_samples_on_a_noisy_finger() {
    let mut def = FingerDef::default_finger();
    def.set("measurement.noise_std", "0.001").unwrap();
    def.set("measurement.noise_seed", "7").unwrap();
    let setup = FingerSetup::new(def);
    let pid = thesis_pid("armax2");
    let r = Reference::Ramp {
        start: setup.rest_delta_r().unwrap(),
        slope: 0.1,
        half_period: 1.0,
        duration: 3.0,
    }
    .samples(0.01);
    let run = |chunk: usize| {
        let mut cl = ClosedLoop::new(
            setup.at_rest().unwrap(),
            pid.clone(),
            r.clone(),
            setup.loop_options(&pid),
        )
        .unwrap();
        let mut streamed = Vec::new();
        while !cl.is_finished() {
            let got = cl.step_n(chunk);
            assert!(got.len() <= chunk);
            streamed.extend_from_slice(got);
        }
        assert!(cl.step_n(5).is_empty());
        assert_eq!(streamed, cl.samples());
        cl.into_trace()
    };
    let whole = run(usize::MAX);
    assert_eq!(whole.samples.len(), r.len());
    for chunk in [1, 7, 100, 333] {
        assert_eq!(run(chunk), whole, "chunk {chunk}");
    }
}

#[test]
fn bumpless_start_at_the_operating_point_produces_no_kick() {
    let setup = FingerSetup::new(FingerDef::default_finger());
    let pid = thesis_pid("armax2");
    let y0 = setup.rest_delta_r().unwrap();
    let r = vec![y0; 50];
    let trace = run_loop(
        setup.at_rest().unwrap(),
        pid.clone(),
        r,
        setup.loop_options(&pid),
    )
    .unwrap();
    assert_eq!(trace.samples[0].u, U0);
    for s in &trace.samples {
        assert!((s.u - U0).abs() < 1e-6, "{s:?}");
        assert!(s.e.abs() < 1e-6);
    }
}

#[test]
fn unstable_loop_on_a_model_stops_at_the_bound_with_its_time_and_no_nan() {
    let m = model("armax2");
    let g = zn_pid_extra(&m, "armax2").unwrap().scaled(3.0);
    let pid = Pid::new(PidConfig::thesis(g.kp, g.ki, g.kd, 0.01)).unwrap();
    let ev = simulate_model(&m, U0, Y0, &pid, &Scenario::thesis(Y0)).unwrap();
    let RunOutcome::Diverged { k, t, reason } = ev.trace.status else {
        panic!("{:?}", ev.trace.status)
    };
    assert!(matches!(
        reason,
        DivergenceReason::Error | DivergenceReason::Input
    ));
    assert!(t > 0.0 && t < 30.0, "{t}");
    assert_eq!(ev.trace.samples.len(), k + 1);
    assert!(
        ev.trace
            .samples
            .iter()
            .all(|s| s.y.is_finite() && s.u.is_finite())
    );
    assert!(!ev.metrics.stable);
    assert_eq!(ev.metrics.diverged_at, Some(t));
    assert!(ev.metrics.main.rmse.is_finite());
    assert!(!ev.metrics.step_ok());
}

#[test]
fn unstable_loop_on_the_finger_stops_with_a_time_and_no_nan() {
    // Positive feedback (the ZN gains with the wrong sign): the finger runs away.
    let setup = FingerSetup::new(FingerDef::default_finger());
    let m = model("armax2");
    let g = zn_pid_extra(&m, "armax2").unwrap().scaled(-0.5);
    let pid = Pid::new(PidConfig::thesis(g.kp, g.ki, g.kd, 0.01)).unwrap();
    let ev = setup
        .simulate(&pid, &setup.thesis_scenario().unwrap())
        .unwrap();
    let t = ev.trace.divergence_time().expect("diverged");
    assert!(t > 0.0 && t < 30.0, "{t}");
    assert!(
        ev.trace
            .samples
            .iter()
            .all(|s| s.y.is_finite() && s.u.is_finite())
    );
    assert!(!ev.metrics.stable && !ev.metrics.step_ok());
    assert!(ev.metrics.hold.is_none());
}

/// Overshoot above the final reference after a unit step on the lag y_{k+1} = 0.99·y_k +
/// 0.01·u_k (static gain 1) with PI kp = 5, ki = 10 and u limited to u0 ± 1.2: the step needs
/// +1, the PI asks for more at first, so it saturates for a second or more and, without
/// anti-windup, its integrator winds up. Returns (overshoot, time saturated).
fn limited_step_overshoot(aw: AntiWindup) -> (f64, f64) {
    let m = softpid::ident::Model::from_polynomials(
        softpid::ident::Structure::Arx,
        0.01,
        1,
        vec![1.0, -0.99],
        vec![0.01],
        vec![1.0],
    )
    .unwrap();
    let cfg = PidConfig {
        limits: Some((U0 - 1.2, U0 + 1.2)),
        anti_windup: aw,
        ..PidConfig::new(5.0, 10.0, 0.0, 0.01)
    };
    let pid = Pid::new(cfg).unwrap();
    let sc = Scenario::plain(Reference::Step {
        initial: Y0,
        height: 1.0,
        at: 0.5,
        duration: 10.0,
    });
    let ev = simulate_model(&m, U0, Y0, &pid, &sc).unwrap();
    assert!(ev.metrics.stable);
    let over = ev
        .trace
        .samples
        .iter()
        .map(|s| s.y - (Y0 + 1.0))
        .fold(f64::NEG_INFINITY, f64::max);
    (over, ev.metrics.main.saturated_s)
}

#[test]
fn anti_windup_cuts_the_overshoot_after_saturation_at_least_threefold() {
    let (none, sat_none) = limited_step_overshoot(AntiWindup::None);
    let (clamp, sat_clamp) = limited_step_overshoot(AntiWindup::Clamping);
    let (back, _) = limited_step_overshoot(AntiWindup::BackCalculation { tt: 0.05 });
    println!(
        "overshoot none {none} clamping {clamp} back-calculation {back}; saturated {sat_none} s / {sat_clamp} s"
    );
    assert!(sat_none > 1.0 && sat_clamp > 0.5, "the limits must be hit");
    assert!(none > 3.0 * clamp.max(0.0), "none {none} clamping {clamp}");
    assert!(
        none > 3.0 * back.max(0.0),
        "none {none} back-calculation {back}"
    );
}

#[test]
fn baseline_ramp_error_on_its_model_is_slope_over_kv_within_one_percent() {
    let arx = model("arx2");
    let cfg = baseline_config(&arx, "ARX(2,2)").unwrap();
    let pid = Pid::new(cfg.clone()).unwrap();
    let g1 = Tf::from_model(&arx).unwrap().dc_gain().unwrap();
    let expected = 0.1 / (cfg.ki * g1);
    let ev = simulate_model(&arx, U0, Y0, &pid, &Scenario::thesis(Y0)).unwrap();
    // Skip the first segment (the start transient); |mean error| alternates sign with the slope.
    for s in &ev.metrics.segments[1..] {
        assert!(
            rel(s.mean_error.abs(), expected) < 0.01,
            "{s:?} vs {expected}"
        );
    }
}

#[test]
fn references_sample_the_thesis_ramp_and_flip_every_five_seconds() {
    let r = Reference::thesis_ramp(1.0);
    let s = r.samples(0.01);
    assert_eq!(s.len(), 3001);
    assert!((s[500] - 1.5).abs() < 1e-12 && (s[1000] - 1.0).abs() < 1e-12);
    assert!((s[250] - 1.25).abs() < 1e-12 && (s[750] - 1.25).abs() < 1e-12);
    assert_eq!(r.flip_times(), vec![5.0, 10.0, 15.0, 20.0, 25.0]);
    let sc = Scenario::thesis(1.0);
    let all = sc.samples(0.01);
    let w = sc.windows(0.01);
    assert_eq!((w.hold, w.step), ((3001, 4001), (4001, 5001)));
    assert_eq!(all.len(), 5001);
    assert!((all[3500] - 1.0).abs() < 1e-12 && (all[4500] - 1.25).abs() < 1e-12);
    let sine = Reference::default_sine(1.0);
    assert!((sine.value(2.5) - 1.25).abs() < 1e-12);
    assert_eq!(sine.flip_times()[0], 2.5);
}

#[test]
fn csv_references_interpolate_and_bad_files_name_the_line() {
    let r = Reference::parse_csv("t,r\n0,1\n1,2\n# comment\n3,0\n", "ref.csv").unwrap();
    assert!((r.value(0.5) - 1.5).abs() < 1e-12);
    assert!((r.value(2.0) - 1.0).abs() < 1e-12);
    assert_eq!(r.value(5.0), 0.0);
    assert_eq!(r.flip_times(), vec![1.0]);
    assert_eq!(r.samples(0.01).len(), 301);
    let err = |text: &str| {
        Reference::parse_csv(text, "ref.csv")
            .unwrap_err()
            .to_string()
    };
    assert_eq!(
        err("t,r\n0,1\n1,x\n"),
        "ref.csv, line 3: expected two numbers, found `1,x`"
    );
    assert!(err("t,r\n0,1\n0,2\n").contains("line 3"));
    assert!(err("0,1\n1,2,3\n").contains("line 2: expected two columns"));
    assert!(err("1,1\n2,2\n").contains("line 1: the first time must be 0"));
    assert!(err("t,r\n0,1\n").contains("at least two data rows"));
    assert!(err("a,b\n0,1\n").contains("header"));
    assert!(err("t,r\n0,1\n1,inf\n").contains("line 3"));
}

#[test]
fn invalid_references_and_options_are_rejected() {
    assert!(
        Reference::Ramp {
            start: 0.0,
            slope: 0.1,
            half_period: 0.0,
            duration: 30.0
        }
        .validate()
        .is_err()
    );
    assert!(
        Reference::Step {
            initial: 0.0,
            height: 1.0,
            at: 40.0,
            duration: 30.0
        }
        .validate()
        .is_err()
    );
    let m = model("arx2");
    let pid = Pid::new(PidConfig::new(1.0, 1.0, 0.0, 0.02)).unwrap();
    let plant = ModelPlant::new(&m, U0, Y0).unwrap();
    assert!(
        ClosedLoop::new(
            plant.clone(),
            pid.clone(),
            vec![1.0; 3],
            LoopOptions::new(0.01, U0, &pid)
        )
        .is_err()
    );
    let pid = Pid::new(PidConfig::new(1.0, 1.0, 0.0, 0.01)).unwrap();
    assert!(
        ClosedLoop::new(
            plant,
            pid.clone(),
            vec![f64::NAN],
            LoopOptions::new(0.01, U0, &pid)
        )
        .is_err()
    );
    let mut p = ModelPlant::new(&m, U0, Y0).unwrap();
    assert!(p.advance(U0, 0.02).is_err());
}
