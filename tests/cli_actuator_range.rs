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

#[test]
fn calibrate_on_a_served_finger_with_a_dead_time_recovers_it_and_writes_a_loadable_finger() {
    // E3 of the twin-calibration issue: gain 0.9, viscous damping 0.001, dead time 0.02 s.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("my-finger.toml");
    let plant = format!(
        "exec:{} plant --set actuation.gain=0.9 --set joints.viscous_damping=0.001 --set actuation.delay=0.02",
        env!("CARGO_BIN_EXE_softpid")
    );
    let o = softpid(&[
        "calibrate",
        "--plant",
        &plant,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let get = |name: &str| {
        doc["params"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()["value"]
            .as_f64()
            .unwrap()
    };
    assert!((get("gain") - 0.9).abs() <= 0.045, "{doc}");
    assert!((get("stiffness") - 1.0).abs() <= 0.05, "{doc}");
    assert!((get("delay") - 0.02).abs() <= 0.01, "{doc}");
    assert!(doc["held_out_fit"].as_f64().unwrap() >= 95.0, "{doc}");
    // The written finger loads, carries the fit and says where it came from.
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# Calibrated by softpid"), "{text}");
    let def = softpid::plant::FingerDef::load(&out).unwrap();
    assert!((def.actuation.gain - get("gain")).abs() < 1e-12);
    assert!((def.actuation.delay - 0.02).abs() <= 0.01);
    assert_eq!(def.input_range(), Some((0.0, 40.0)));
    // Bad parameter names are refused, naming the ones there are.
    let o = softpid(&["calibrate", "x.csv", "--params", "stiffness,colour"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no parameter `colour`; the parameters are stiffness"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn run_on_the_served_finger_calibrates_its_twin_and_qualifies_the_adopted_controller_there() {
    let dir = tempfile::tempdir().unwrap();
    let s_path = dir.path().join("s.json");
    let plant = format!("exec:{} plant", env!("CARGO_BIN_EXE_softpid"));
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
    let c = &doc["calibration"];
    assert!(
        c["summary"].as_str().unwrap().starts_with(
            "twin: calibrated from the calibration experiment on `softpid finger somo-finger`"
        ),
        "{c}"
    );
    // The served finger is the nominal one: the fit finds it again.
    for p in c["params"].as_array().unwrap() {
        let (v, n) = (p["value"].as_f64().unwrap(), p["nominal"].as_f64().unwrap());
        match p["name"].as_str().unwrap() {
            "stiffness" | "gain" => assert!((v - n).abs() <= 0.03 * n, "{p}"),
            "friction" => assert!((v - n).abs() <= 0.1 * n, "{p}"),
            "lag" | "delay" => assert!(v <= 0.005, "{p}"),
            "tip-mass" => assert!(v <= 0.001, "{p}"),
            _ => {}
        }
    }
    assert!(c["held_out_fit"].as_f64().unwrap() >= 99.0, "{c}");
    assert_eq!(doc["adopted"]["verified"], true, "{}", doc["adopted"]);
    assert_eq!(doc["on_plant"]["all_pass"], true, "{}", doc["on_plant"]);
    let (s, _) = softpid::session::Session::load(&s_path).unwrap();
    assert!(s.finger.nominal.is_some() && s.finger.calibration.is_some());
    let md = softpid::report::to_markdown(&softpid::report::render(&s).unwrap());
    assert!(
        md.contains("The twin: calibrated from"),
        "the report says so"
    );
}
