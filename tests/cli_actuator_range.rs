//! The actuator's input range through the binary (docs/architecture.md §3.12): a finger too
//! stiff for the thesis ramp inside 0–40 is adopted NOT VERIFIED with a verdict naming the range
//! and the input it needs, `simulate` refuses that ramp with the operating point that centres
//! it and runs at that point limited to the range, and a PRBS outside the range is refused.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::process::{Command, Output};

fn softpid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softpid"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const ZN: &str = "66.577,816.438,1.3573";

fn armax2() -> String {
    common::reference("closedloop/armax2.json")
        .display()
        .to_string()
}

#[test]
fn run_on_a_finger_too_stiff_for_the_ramp_adopts_not_verified_naming_the_range_and_the_input() {
    let o = softpid(&["run", "--set", "joints.stiffness=260", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        doc["recommended"],
        serde_json::Value::Null,
        "{}",
        doc["adopted"]
    );
    let a = &doc["adopted"];
    assert_eq!(a["kind"], "none_qualified", "{a}");
    assert_eq!(a["verified"], false, "{a}");
    let verdict = a["verdict"].as_str().unwrap();
    assert!(
        verdict.contains("no candidate can track inside the actuator range")
            && verdict.contains("needs u ≈ 43.1, range 0–40")
            && verdict.contains("(--u0 12.3)"),
        "{verdict}"
    );
    assert_eq!(doc["input_range"], serde_json::json!([0.0, 40.0]));
    // Every candidate ran limited to the range, and none tracks the ramp without saturating.
    for c in doc["candidates"].as_array().unwrap() {
        assert!(
            c["metrics"]["saturated_s"].as_f64().unwrap() > 0.0 || c["qualifies"] == false,
            "{}",
            c["name"]
        );
        assert_eq!(c["qualifies"], false, "{}", c["name"]);
    }
}

#[test]
fn run_at_the_suggested_operating_point_recommends_a_controller_that_never_saturates() {
    let o = softpid(&[
        "run",
        "--set",
        "joints.stiffness=260",
        "--u0",
        "12.3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["adopted"]["verified"], true, "{}", doc["adopted"]);
    assert_eq!(doc["u0"], 12.3);
    let m = &doc["metrics"];
    assert_eq!(m["saturated_s"], 0.0, "{m}");
    assert!(m["rmse_after_first_flip"].as_f64().unwrap() < 0.002, "{m}");
}

#[test]
fn simulate_refuses_a_ramp_beyond_the_range_and_suggests_the_operating_point_that_centres_it() {
    let base = [
        "simulate",
        "--set",
        "joints.stiffness=260",
        "--model",
        &armax2(),
        "--gains",
        ZN,
        "--extra-integrator",
    ];
    let o = softpid(&base);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("--reference ramp from u₀ = 27.5 reaches ΔR 1.321 cm")
            && e.contains("beyond the actuator range: needs u ≈ 43.1, range 0–40")
            && e.contains("the operating point u₀ = 12.3 centres it (--u0 12.3)"),
        "{e}"
    );
    assert_eq!(e.trim().lines().count(), 1, "one sentence: {e}");
    // At the suggested point it runs, limited to the finger's range with back-calculation.
    let mut args = base.to_vec();
    args.extend(["--u0", "12.3", "--json"]);
    let o = softpid(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let notes: Vec<&str> = doc["notes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|n| n.as_str())
        .collect();
    assert!(
        notes
            .iter()
            .any(|n| n.starts_with("output limited to 0–40 with back-calculation anti-windup")),
        "{notes:?}"
    );
}

#[test]
fn simulate_without_limits_on_purpose_says_so() {
    let o = softpid(&[
        "simulate",
        "--model",
        &armax2(),
        "--gains",
        ZN,
        "--extra-integrator",
        "--limits",
        "none",
        "--no-checks",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let notes = doc["notes"].to_string();
    assert!(
        notes.contains("output limits removed on purpose"),
        "{notes}"
    );
}

#[test]
fn a_prbs_outside_the_fingers_range_is_refused_with_the_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.csv");
    let o = softpid(&["experiment", "--high", "45", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("--high") && e.contains("45 lies outside the plant's input range 0–40"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written");
}

#[test]
fn a_plant_declaring_a_tighter_range_makes_it_the_sessions_and_says_so() {
    // The served finger declares 0–35: tighter than the finger's 0–40, so the session's range
    // becomes 0–35, every candidate is limited to it, and the thesis ramp from u₀ = 27.5 (its
    // top needs u = 37.6) is beyond it: NOT VERIFIED, naming the range.
    let dir = tempfile::tempdir().unwrap();
    let s_path = dir.path().join("s.json");
    let plant = format!("exec:{} plant --range 0,35", env!("CARGO_BIN_EXE_softpid"));
    let o = softpid(&[
        "run",
        "--plant",
        &plant,
        "--session-out",
        s_path.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["input_range"], serde_json::json!([0.0, 35.0]));
    let range = doc["range"].as_str().unwrap();
    assert!(
        range.starts_with("input range 0–35: the plant `softpid finger somo-finger")
            && range.ends_with("declares it, tighter than the finger's 0–40"),
        "{range}"
    );
    let verdict = doc["adopted"]["verdict"].as_str().unwrap();
    assert!(verdict.contains("range 0–35"), "{verdict}");
    let (s, _) = softpid::session::Session::load(&s_path).unwrap();
    assert_eq!(s.finger.definition.input_range(), Some((0.0, 35.0)));
    assert!(matches!(
        s.finger.range_source,
        softpid::session::RangeSource::Plant {
            declared: (0.0, 35.0),
            finger: Some((0.0, 40.0)),
            ..
        }
    ));
    for c in &s.verification.result.as_ref().unwrap().candidates {
        if c.candidate.name != softpid::sim::candidates::USER_CANDIDATE {
            assert_eq!(
                c.candidate.config.limits,
                Some((0.0, 35.0)),
                "{}",
                c.candidate.name
            );
        }
    }
    assert_eq!(
        s.controller.result.as_ref().unwrap().pid.limits,
        Some((0.0, 35.0))
    );
}
