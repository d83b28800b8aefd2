//! `softpid tune` end to end: the binary's JSON document, and bad input → exit 2 with a
//! sentence naming the file or field.
#![allow(clippy::unwrap_used)]

mod control_common;

use std::process::Command;

use control_common::{closedloop_path, rel};
use serde_json::Value;

fn tune(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_softpid"))
        .arg("tune")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn tune_json(args: &[&str]) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    let (code, out, err) = tune(&a);
    assert_eq!(code, 0, "stderr: {err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn zn_with_extra_integrator_on_armax2_reports_the_design_keys() {
    let m = closedloop_path("armax2");
    let d = tune_json(&["--model", &m, "--extra-integrator"]);
    assert!(rel(d["ku"].as_f64().unwrap(), 110.96104263100486) < 1e-9);
    assert!(rel(d["pu"].as_f64().unwrap(), 0.16309053392700767) < 1e-9);
    assert!(
        rel(
            d["wu"].as_f64().unwrap(),
            2.0 * std::f64::consts::PI / 0.16309053392700767
        ) < 1e-9
    );
    let kp = d["gains"]["kp"].as_f64().unwrap();
    assert!(rel(kp, 0.6 * 110.96104263100486) < 1e-9);
    assert!(d["gains"]["ki"].is_f64() && d["gains"]["kd"].is_f64());
    assert_eq!(d["extra_integrator"], true);
    assert_eq!(d["loop_type"], 2);
    assert_eq!(d["ramp_ess"], 0.0);
    assert_eq!(d["stable"], true);
    for k in ["gm", "pm", "wgc", "wpc", "ms"] {
        assert!(d["margins"][k].is_f64(), "margins.{k}");
    }
    let poles = d["closed_loop_poles"].as_array().unwrap();
    assert_eq!(poles.len(), 4);
    assert!(poles.iter().all(|p| p.as_array().unwrap().len() == 2));
    // The design gain lies in a stable interval whose upper end is the gain margin.
    let gm = d["margins"]["gm"].as_f64().unwrap();
    let iv = d["stable_gain_factors"].as_array().unwrap();
    assert!(
        iv.iter()
            .any(|v| v[0].as_f64().unwrap() < 1.0 && rel(v[1].as_f64().unwrap(), gm) < 1e-12)
    );
    // Ramp RMSE of ZN on its model: tests/data/reference/README.md, 0.00580 cm.
    assert!((d["ramp_response"]["rmse"].as_f64().unwrap() - 0.0058).abs() < 5e-6);
}

#[test]
fn arx2_pi_baseline_crosses_at_minus_one_and_is_type_one() {
    let m = closedloop_path("arx2");
    let d = tune_json(&["--model", &m, "--method", "zn-pi"]);
    assert_eq!(d["pu"], 0.02);
    assert_eq!(d["ultimate_at_minus_one"], true);
    assert_eq!(d["loop_type"], 1);
    let kv = d["error_constants"]["kv"].as_f64().unwrap();
    assert!(rel(d["ramp_ess"].as_f64().unwrap(), 0.1 / kv) < 1e-12);
    assert!(
        d["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains("z = −1"))
    );
}

#[test]
fn arx_model_file_without_c_means_c_equals_one_as_matlab_idpoly() {
    // MATLAB's idpoly(A, B) and every ARX user leave C out: the file without "c" must tune
    // exactly like the same file with "c": [1.0].
    let text = std::fs::read_to_string(closedloop_path("arx2")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("c");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("arx2_no_c.json");
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    let without = tune_json(&["--model", p.to_str().unwrap(), "--method", "zn-pi"]);
    let with = tune_json(&["--model", &closedloop_path("arx2"), "--method", "zn-pi"]);
    assert_eq!(without["gains"], with["gains"]);
    assert_eq!(without["ku"], with["ku"]);
    let m: softpid::ident::Model = serde_json::from_value(v).unwrap();
    assert_eq!(m.c, vec![1.0]);
    m.validate().unwrap();
}

#[test]
fn optimise_method_improves_on_ziegler_nichols() {
    let m = closedloop_path("armax2");
    let d = tune_json(&["--model", &m, "--extra-integrator", "--method", "optimise"]);
    let o = &d["optimiser"];
    assert!(o["ramp_rmse"].as_f64().unwrap() < o["start_ramp_rmse"].as_f64().unwrap());
    assert!(o["ms"].as_f64().unwrap() <= o["ms_max"].as_f64().unwrap() * (1.0 + 1e-9));
    // The Pareto view: each feasible point respects its bound; looser bounds do better here.
    let curve = o["tradeoff"].as_array().unwrap();
    assert_eq!(curve.len(), 5);
    let feasible: Vec<(f64, f64, f64)> = curve
        .iter()
        .filter(|p| !p["ramp_rmse"].is_null())
        .map(|p| {
            (
                p["ms_max"].as_f64().unwrap(),
                p["ms"].as_f64().unwrap(),
                p["ramp_rmse"].as_f64().unwrap(),
            )
        })
        .collect();
    assert!(feasible.len() >= 3);
    for w in feasible.windows(2) {
        assert!(w[1].2 < w[0].2, "{feasible:?}");
    }
    assert!(feasible.iter().all(|(b, ms, _)| *ms <= b * (1.0 + 1e-9)));
}

#[test]
fn no_finite_ultimate_gain_is_null_with_a_note_or_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nocross.json");
    // G = (1 − 0.5q⁻¹)/(1 − 0.2q⁻¹): the P-only pole moves from 0.2 to the zero at 0.5.
    std::fs::write(
        &p,
        r#"{"structure":"arx","ts":0.01,"nk":0,"a":[1,-0.2],"b":[1,-0.5],"c":[1]}"#,
    )
    .unwrap();
    let ps = p.to_str().unwrap();
    let (code, _, err) = tune(&["--model", ps]);
    assert_eq!(code, 2);
    assert!(
        err.contains("nocross.json") && err.contains("--gains"),
        "{err}"
    );
    let d = tune_json(&["--model", ps, "--gains", "1,0,0"]);
    assert!(d["ku"].is_null() && d["wu"].is_null() && d["pu"].is_null());
    assert!(
        d["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains("no finite ultimate gain"))
    );
    assert_eq!(d["margins"]["gm"], Value::Null);
}

#[test]
fn human_readable_output_names_the_quantities() {
    let m = closedloop_path("armax2");
    let (code, out, _) = tune(&["--model", &m, "--extra-integrator"]);
    assert_eq!(code, 0);
    for w in [
        "ku =",
        "Pu =",
        "kp =",
        "loop type 2",
        "GM =",
        "PM =",
        "Ms =",
        "stable: true",
    ] {
        assert!(out.contains(w), "missing {w} in\n{out}");
    }
}

#[test]
fn bad_input_exits_2_with_a_sentence_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let good = closedloop_path("armax2");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--model".into(), "/nonexistent/m.json".into()],
            "/nonexistent/m.json",
        ),
        (
            vec!["--model".into(), write("bad.json", "{not json")],
            "bad.json",
        ),
        (
            vec![
                "--model".into(),
                write(
                    "nots.json",
                    r#"{"structure":"arx","nk":1,"a":[1],"b":[1],"c":[1]}"#,
                ),
            ],
            "`ts`",
        ),
        (
            vec![
                "--model".into(),
                write(
                    "monic.json",
                    r#"{"structure":"arx","ts":0.01,"nk":1,"a":[2,1],"b":[1],"c":[1]}"#,
                ),
            ],
            "`a`",
        ),
        (
            vec![
                "--model".into(),
                write(
                    "arxc.json",
                    r#"{"structure":"arx","ts":0.01,"nk":1,"a":[1,-0.5],"b":[1],"c":[1,0.3]}"#,
                ),
            ],
            "ARX",
        ),
        (
            vec![
                "--model".into(),
                good.clone(),
                "--derivative".into(),
                "forward".into(),
            ],
            "extra integrator",
        ),
        (
            vec![
                "--model".into(),
                good.clone(),
                "--gains".into(),
                "1,nan,0".into(),
            ],
            "--gains",
        ),
        (
            vec![
                "--model".into(),
                good.clone(),
                "--gains".into(),
                "1,2".into(),
            ],
            "--gains",
        ),
        (
            vec![
                "--model".into(),
                good.clone(),
                "--method".into(),
                "magic".into(),
            ],
            "--method",
        ),
        (
            vec![
                "--model".into(),
                good.clone(),
                "--derivative".into(),
                "sideways".into(),
            ],
            "--derivative",
        ),
        (
            vec!["--model".into(), good, "--ms-max".into(), "0.5".into()],
            "--ms-max",
        ),
    ];
    for (args, needle) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, out, err) = tune(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty());
        assert!(err.contains(needle), "{args:?}: `{err}` lacks `{needle}`");
        assert_eq!(err.trim().lines().count(), 1, "one sentence: {err}");
    }
}

#[test]
fn robust_models_flag_reports_the_baseline_as_unstable_elsewhere() {
    // tests/data/reference/README.md: the ZN-PI designed on ARX(2,2) is called unstable by every
    // other identified model.
    let others = ["armax2", "armax3", "armax4", "arx4"]
        .map(closedloop_path)
        .join(",");
    let d = tune_json(&[
        "--model",
        &closedloop_path("arx2"),
        "--method",
        "zn-pi",
        "--robust-models",
        &others,
    ]);
    assert_eq!(d["robust"]["n_models"], 4);
    assert_eq!(d["robust"]["n_stable"], 0);
    assert!(d["robust"]["worst_ms"].is_null());
    // Robust optimisation of the thesis PID over ARMAX(3) and ARMAX(4), Ms ≤ 3.
    let set = ["armax3", "armax4"].map(closedloop_path).join(",");
    let d = tune_json(&[
        "--model",
        &closedloop_path("armax2"),
        "--extra-integrator",
        "--method",
        "optimise",
        "--ms-max",
        "3",
        "--robust-models",
        &set,
    ]);
    assert_eq!(d["robust"]["n_stable"], 2);
    assert!(d["robust"]["worst_ms"].as_f64().unwrap() <= 3.0 * (1.0 + 1e-9));
    let (code, _, err) = tune(&[
        "--model",
        &closedloop_path("armax2"),
        "--robust-models",
        "/nonexistent/x.json",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/x.json"));
}
