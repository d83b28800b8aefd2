//! `softpid simulate` and `softpid run` through the binary: JSON keys of docs/architecture.md §5, the
//! trace file, exit code 2 with one sentence naming the flag or file on bad input.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_softpid"))
}

fn data(name: &str) -> String {
    common::reference(&format!("closedloop/{name}"))
        .display()
        .to_string()
}

const ZN: &str = "66.577,816.438,1.3573";

#[test]
fn simulate_json_has_the_design_keys_and_the_baseline() {
    let out = bin()
        .args(["simulate", "--model", &data("armax2.json"), "--gains", ZN])
        .args(["--extra-integrator", "--baseline", "--baseline-model"])
        .arg(data("arx2.json"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["stable"], true);
    for k in [
        "rmse",
        "rmse_after_first_flip",
        "iae",
        "max_abs_error",
        "control_effort",
        "saturated_s",
        "hold_ptp",
        "hunting",
        "step_ok",
    ] {
        assert!(!v["metrics"][k].is_null(), "metrics.{k}");
        assert!(
            !v["baseline"]["metrics"][k].is_null(),
            "baseline.metrics.{k}"
        );
    }
    assert_eq!(v["metrics"]["hunting"], true);
    assert_eq!(v["baseline"]["metrics"]["step_ok"], false);
    let me = v["baseline"]["ramp_error"].as_f64().unwrap();
    let pe = v["baseline"]["ramp_error_predicted"].as_f64().unwrap();
    assert!((me - pe).abs() / pe < 0.02, "{me} vs {pe}");
}

#[test]
fn simulate_writes_the_trace_and_runs_on_the_model_as_plant() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("trace.csv");
    let out = bin()
        .args(["simulate", "--model", &data("armax2.json"), "--gains", ZN])
        .args([
            "--extra-integrator",
            "--plant",
            "model",
            "--reference",
            "step",
            "--no-checks",
        ])
        .arg("--out")
        .arg(&p)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "t,r,y,u,e,saturated");
    assert_eq!(lines.count(), 1001);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("rmse") && stdout.contains("hunting"),
        "{stdout}"
    );
}

#[test]
fn simulate_with_a_csv_reference_and_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let r = dir.path().join("r.csv");
    std::fs::write(&r, "t,r\n0,1.2712\n1,1.3712\n2,1.2712\n").unwrap();
    let out = bin()
        .args(["simulate", "--model", &data("armax2.json"), "--gains", ZN])
        .args([
            "--extra-integrator",
            "--dead-band",
            "0.002",
            "--no-checks",
            "--sweep",
            "--json",
        ])
        .arg("--reference")
        .arg(&r)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["sweep"].as_array().unwrap();
    assert_eq!(rows.len(), 13);
    assert_eq!(rows[0]["variation"], "stiffness ×0.7");
    assert!(rows.iter().all(|r| r["metrics"]["rmse"].is_number()));
}

fn bad(args: &[&str]) -> String {
    let out = bin().args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    assert!(out.stdout.is_empty());
    let e = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    e
}

#[test]
fn bad_input_exits_2_with_one_sentence_naming_the_flag_or_file() {
    let m = data("armax2.json");
    assert!(bad(&["simulate", "--model", &m, "--gains", "1,2"]).contains("--gains"));
    assert!(
        bad(&["simulate", "--model", "/nonexistent.json", "--gains", ZN])
            .contains("/nonexistent.json")
    );
    assert!(
        bad(&[
            "simulate",
            "--model",
            &m,
            "--gains",
            ZN,
            "--reference",
            "zigzag"
        ])
        .contains("--reference")
    );
    assert!(
        bad(&[
            "simulate",
            "--model",
            &m,
            "--gains",
            ZN,
            "--reference",
            "/no/such.csv"
        ])
        .contains("/no/such.csv")
    );
    assert!(
        bad(&["simulate", "--model", &m, "--gains", ZN, "--plant", "moon"]).contains("--plant")
    );
    assert!(
        bad(&[
            "simulate",
            "--model",
            &m,
            "--gains",
            ZN,
            "--set",
            "joints.stiffness=-3"
        ])
        .contains("stiffness")
    );
    assert!(
        bad(&["simulate", "--model", &m, "--gains", ZN, "--limits", "5,1"]).contains("--limits")
    );
    assert!(
        bad(&[
            "simulate",
            "--model",
            &m,
            "--gains",
            ZN,
            "--baseline",
            "--baseline-model",
            "/no/arx.json"
        ])
        .contains("/no/arx.json")
    );
    assert!(bad(&["simulate", "--session", "/no/s.json"]).contains("/no/s.json"));
    let dir = tempfile::tempdir().unwrap();
    let r = dir.path().join("r.csv");
    std::fs::write(&r, "t,r\n0,1\n0.5,x\n").unwrap();
    let e = bad(&[
        "simulate",
        "--model",
        &m,
        "--gains",
        ZN,
        "--extra-integrator",
        "--reference",
        r.to_str().unwrap(),
    ]);
    assert!(e.contains("line 3"), "{e}");
}

#[test]
fn run_saves_a_loadable_session_and_its_report_and_simulate_reruns_the_session() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("s.json");
    let report = dir.path().join("report");
    let out = bin()
        .args(["run", "--json", "--session-out"])
        .arg(&session)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (s, warnings) = softpid::session::Session::load(&session).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert!(
        s.simulation.result.is_some(),
        "the saved session holds the simulation"
    );
    assert!(report.join("report.html").is_file());
    let out = bin()
        .args(["simulate", "--json", "--session"])
        .arg(&session)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let stored = &s.simulation.result.as_ref().unwrap().controller.metrics;
    assert_eq!(
        v["metrics"]["rmse"].as_f64().unwrap(),
        stored.main.rmse,
        "same run, same numbers"
    );
    assert!(bad(&["simulate", "--session", "/no/s.json"]).contains("/no/s.json"));
}

#[test]
fn simulate_baseline_without_a_model_fits_arx_on_a_fresh_experiment() {
    let out = bin()
        .args(["simulate", "--model", &data("armax2.json"), "--gains", ZN])
        .args(["--extra-integrator", "--baseline", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let me = v["baseline"]["ramp_error"].as_f64().unwrap();
    let pe = v["baseline"]["ramp_error_predicted"].as_f64().unwrap();
    assert!((me - pe).abs() / pe < 0.02, "{me} vs {pe}");
}

#[test]
fn run_prints_one_json_document_with_candidates_and_the_recommendation() {
    let out = bin().args(["run", "--json"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let name = v["recommended"].as_str().unwrap();
    let cands = v["candidates"].as_array().unwrap();
    let rec = cands.iter().find(|c| c["name"] == name).unwrap();
    assert_eq!(rec["metrics"], v["metrics"]);
    assert_eq!(v["stable"], true);
    assert!(v["metrics"]["rmse_after_first_flip"].as_f64().unwrap() < 0.025);
    assert!(v["metrics"]["hold_ptp"].as_f64().unwrap() < 0.01);
    assert_eq!(v["metrics"]["hunting"], false);
    assert_eq!(v["metrics"]["step_ok"], true);
    assert!(cands.iter().any(|c| c["metrics"]["hunting"] == true));
    assert_eq!(v["baseline"]["metrics"]["step_ok"], false);
    for c in cands {
        for k in ["kp", "ki", "kd"] {
            assert!(c["gains"][k].is_number());
        }
    }
}
