//! The default pipeline on somo-finger.toml, as the session's steps (`softpid run` runs
//! exactly these): experiment → order table → models → tuning → candidates on the finger →
//! the recommended one adopted → simulated. The recommended controller is stable, tracks the thesis
//! ramp with RMSE after the first flip below 0.025 cm, does not hunt in the hold (residual
//! peak-to-peak below 0.01 cm) and survives the 0.25 cm step; hunting and the baseline's
//! failure after the step are flagged; the baseline's ramp error is slope/(ki·g) within 2 %.
#![allow(clippy::unwrap_used, missing_docs)]

use softpid::plant::FingerDef;
use softpid::session::{AdoptionKind, Session, pipeline};

#[test]
fn default_pipeline_on_the_somo_finger_meets_the_acceptance() {
    let def = FingerDef::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/fingers/somo-finger.toml"
    )))
    .unwrap();
    let mut session = Session::default_scenario();
    session.finger.definition = def;
    pipeline::run_all(&mut session).unwrap();
    let res = session.verification.result.clone().unwrap();
    for c in &res.candidates {
        let m = &c.metrics;
        println!(
            "{:34} kp {:8.3} ki {:8.3} kd {:6.3} rmse>flip {:.5} hold p-p {:.5} hunting {} step_ok {} model stable {:?}",
            c.candidate.name,
            c.candidate.config.kp,
            c.candidate.config.ki,
            c.candidate.config.kd,
            m.after_first_flip.rmse,
            m.hold_ptp().unwrap_or(f64::NAN),
            m.hunting(),
            m.step_ok(),
            c.model_loop_stable
        );
    }
    assert!(res.skipped.is_empty(), "{:?}", res.skipped);
    let best = &res.candidates[res.recommended.expect("a recommendation")];
    println!("recommended {}", best.candidate.name);
    // The session carries it: adopted as recommended, tuned on the session's model, simulated.
    let a = session.verification.adopted.as_ref().unwrap();
    assert_eq!(a.kind, AdoptionKind::Recommended);
    assert!(a.verified);
    assert_eq!(a.name, best.candidate.name);
    let r = session.controller.result.as_ref().unwrap();
    assert_eq!(r.pid, best.candidate.config);
    let sim = session.simulation.result.as_ref().unwrap();
    assert_eq!(
        sim.controller.metrics, best.metrics,
        "the Simulate step runs the adopted controller exactly as the table did"
    );
    let m = &best.metrics;
    assert!(m.stable && best.model_loop_stable == Some(true));
    assert!(
        m.after_first_flip.rmse < 0.025,
        "{}",
        m.after_first_flip.rmse
    );
    assert!(m.hold_ptp().unwrap() < 0.01);
    assert!(!m.hunting() && m.step_ok());
    // The thesis controller (ZN PID + extra integrator on the recommended model) hunts.
    let n = res.models.recommended.name.clone();
    let thesis = res
        .candidates
        .iter()
        .find(|c| c.candidate.name == format!("ZN PID+I {n}"))
        .unwrap();
    assert!(thesis.metrics.hunting());
    // The baseline fails the step, and its ramp error is slope/(ki·g).
    let base = res
        .candidates
        .iter()
        .find(|c| c.candidate.baseline)
        .unwrap();
    assert!(!base.metrics.step_ok() && !base.qualifies());
    let s = &base.metrics.segments[1..];
    let measured = s.iter().map(|g| g.mean_error.abs()).sum::<f64>() / s.len() as f64;
    let predicted = 0.1 / (base.candidate.config.ki * res.static_gain);
    println!("baseline ramp error {measured} vs slope/(ki·g) {predicted}");
    assert!((measured - predicted).abs() / predicted < 0.02);
}

#[test]
fn cancelled_extra_trials_and_baseline_stop_and_say_so() {
    let mut s = Session::default_scenario();
    pipeline::run_experiment(&mut s).unwrap();
    s.identification.settings.trials = 3;
    // Not cancelled: the session's dataset and two more trials.
    let all = pipeline::trial_datasets_until(&s, &|| false).unwrap();
    assert_eq!(all.len(), 3);
    assert_eq!(
        all,
        pipeline::trial_datasets(&s).unwrap(),
        "the same trials"
    );
    let e = pipeline::trial_datasets_until(&s, &|| true).unwrap_err();
    assert!(e.to_string().contains("cancelled"), "{e}");
    // The baseline's run stops at its first sample.
    let setup = pipeline::finger_setup(&s);
    let sc = softpid::sim::Scenario::thesis(setup.rest_delta_r().unwrap());
    let e = pipeline::baseline_result_until(&s, &setup, &sc, &|| true).unwrap_err();
    assert!(e.to_string().contains("cancelled"), "{e}");
    let b = pipeline::baseline_result_until(&s, &setup, &sc, &|| false).unwrap();
    assert_eq!(b, pipeline::baseline_result(&s, &setup, &sc).unwrap());
}
