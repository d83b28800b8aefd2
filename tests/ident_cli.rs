//! `softpid identify` end to end: the binary on the reference files, JSON keys of docs/architecture.md §5,
//! the model file, and exit code 2 with a sentence naming the file or flag on bad input.
#![allow(clippy::unwrap_used)]

mod ident_common;

use std::process::{Command, Output};

use serde_json::Value;
use softpid::ident::Model;

fn reference(rel: &str) -> String {
    ident_common::reference(rel).display().to_string()
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softpid"))
        .arg("identify")
        .args(args)
        .output()
        .unwrap()
}

fn json(args: &[&str]) -> Value {
    let out = run(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn bad(args: &[&str]) -> String {
    let out = run(args);
    assert_eq!(
        out.status.code(),
        Some(2),
        "stdout {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(out.stdout.is_empty());
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn finger_json_recommends_an_order_with_validation_fit_above_75_percent() {
    let f = reference("finger/prbs_seed1.csv");
    for extra in [&[][..], &["--no-detrend"][..], &["--nc-mode", "one"][..]] {
        let mut args = vec![
            f.as_str(),
            "--held-before",
            "--est-range",
            "251..810",
            "--val-range",
            "811..1050",
            "--json",
        ];
        args.extend_from_slice(extra);
        let doc = json(&args);
        let n = doc["recommended"]["n"].as_u64().unwrap();
        let rows = doc["orders"].as_array().unwrap();
        assert_eq!(rows.len(), 10);
        let row = rows.iter().find(|r| r["n"].as_u64() == Some(n)).unwrap();
        for key in [
            "n",
            "na",
            "nb",
            "nc",
            "nk",
            "aic",
            "bic",
            "fpe",
            "rmse",
            "fit",
            "val_fit",
            "stable",
            "cancellations",
            "white",
        ] {
            assert!(row.get(key).is_some(), "missing key {key}");
        }
        let val = row["val_fit"].as_f64().unwrap();
        eprintln!(
            "{extra:?}: n = {n}, val fit {val:.1} %, reason: {}",
            doc["recommended"]["reason"]
        );
        assert!(val >= 75.0);
        // The reported model (exact-likelihood refit) validates as well.
        assert!(doc["model_val_scores"]["fit"].as_f64().unwrap() >= 75.0);
        assert_eq!(doc["nk"], 1);
        assert_eq!(doc["detrend"], !extra.contains(&"--no-detrend"));
        let model = &doc["model"];
        for key in ["structure", "ts", "nk", "a", "b", "c", "std", "loss"] {
            assert!(model.get(key).is_some(), "model misses {key}");
        }
        assert_eq!(model["a"].as_array().unwrap().len() as u64, n + 1);
    }
}

#[test]
fn single_armax_model_is_written_as_a_model_file_that_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("armax2.json");
    let f = reference("ident/armax_truth_seed1.csv");
    let o = out.display().to_string();
    let doc = json(&[
        &f,
        "--na",
        "2",
        "--nb",
        "2",
        "--nc",
        "1",
        "--nk",
        "0",
        "--est-range",
        "250..800",
        "--val-range",
        "800..1050",
        "--model-out",
        &o,
        "--json",
    ]);
    assert_eq!(doc["orders"].as_array().unwrap().len(), 1);
    assert_eq!(doc["nk_estimated"], false);
    let m: Model = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    m.validate().unwrap();
    assert_eq!((m.na(), m.nb(), m.nc(), m.nk), (2, 2, 1, 0));
    assert!((m.a[1] + 1.498).abs() < 3.0 * 0.0138);
    assert!((m.c[1] - 0.945).abs() < 3.0 * 0.0141);
    let info = m.estimation.unwrap();
    assert_eq!((info.start, info.end), (250, 800));
    assert!(info.converged);
}

#[test]
fn text_output_shows_the_table_and_the_reason() {
    let f = reference("ident/armax_truth_seed1.csv");
    let out = run(&[
        &f,
        "--orders",
        "1..4",
        "--nc1",
        "--est-range",
        "250..800",
        "--val-range",
        "800..1050",
    ]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(s.contains("recommended: n = 2"), "{s}");
    assert!(s.contains("detrended (means removed)"));
    let raw = run(&[&f, "--orders", "2", "--nc1", "--no-detrend"]);
    assert!(
        String::from_utf8(raw.stdout)
            .unwrap()
            .contains("raw data (not detrended)")
    );
    assert!(s.contains("nk = 0 (estimated)"));
}

#[test]
fn arx_structure_and_two_trials_work() {
    let a = reference("ident/armax_truth_seed1.csv");
    let b = reference("ident/armax_truth_seed2.csv");
    let doc = json(&[
        &a,
        &b,
        "--structure",
        "arx",
        "--orders",
        "1..3",
        "--trials",
        "2",
        "--json",
    ]);
    assert_eq!(doc["trials"], 2);
    assert_eq!(doc["structure"], "arx");
    assert!(
        doc["orders"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["nc"] == 0)
    );
    // Default estimation rows: after the file's 2.5 s warm-up (design default).
    assert_eq!(doc["estimation"]["start"], 250);
}

#[test]
fn bad_input_exits_2_with_a_sentence_naming_the_file_or_flag() {
    let f = reference("ident/armax_truth_seed1.csv");
    let e = bad(&["/nonexistent/data.csv"]);
    assert!(e.contains("/nonexistent/data.csv"), "{e}");
    let e = bad(&[&f, "--est-range", "800..250"]);
    assert!(e.contains("--est-range"), "{e}");
    let e = bad(&[&f, "--orders", "0..12"]);
    assert!(e.contains("--orders"), "{e}");
    let e = bad(&[&f, "--trials", "3"]);
    assert!(e.contains("--trials 3"), "{e}");
    let e = bad(&[&f, "--est-range", "250..5000"]);
    assert!(
        e.contains("250..5000") && e.contains("armax_truth_seed1.csv"),
        "{e}"
    );
    let e = bad(&[&f, "--order", "12", "--orders", "1..3"]);
    assert!(e.contains("--order 12"), "{e}");
    let e = bad(&[&f, "--structure", "arx", "--na", "2", "--nc", "1"]);
    assert!(e.contains("--nc"), "{e}");
}

#[test]
fn constant_input_and_nan_files_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let flat = dir.path().join("flat.csv");
    let mut s = String::from("t,u,y\n");
    for k in 0..600 {
        s.push_str(&format!(
            "{:.2},27.5,{}\n",
            k as f64 * 0.01,
            1.0 + 0.001 * ((k * 7) % 5) as f64
        ));
    }
    std::fs::write(&flat, &s).unwrap();
    let e = bad(&[flat.to_str().unwrap(), "--orders", "2"]);
    assert!(
        e.contains("persistently exciting of order 0") && e.contains("nb = 2"),
        "{e}"
    );
    let nan = dir.path().join("nan.csv");
    std::fs::write(&nan, s.replacen("27.5,1.002", "27.5,NaN", 1)).unwrap();
    let e = bad(&[nan.to_str().unwrap()]);
    assert!(e.contains("nan.csv"), "{e}");
}

#[test]
fn a_separate_validation_file_is_used_for_val_fit() {
    let a = reference("ident/armax_truth_seed1.csv");
    let b = reference("ident/armax_truth_seed2.csv");
    let doc = json(&[&a, "--orders", "2", "--nc1", "--validation", &b, "--json"]);
    assert_eq!(doc["validation_file"], b.as_str());
    assert_eq!(doc["validation"]["start"], 250);
    assert_eq!(doc["validation"]["end"], 1050);
    let val = doc["orders"][0]["val_fit"].as_f64().unwrap();
    assert!(val > 70.0, "{val}");
}

/// The other PyBullet records of the repository (tests/data/reference/pybullet: a stiff short finger, a
/// tip mass, PRBS seed 2), checked the way the acceptance checks prbs_seed1.csv.
#[test]
fn other_pybullet_records_recommend_an_order_with_validation_fit_above_75_percent() {
    let dir = ident_common::data("reference/pybullet");
    let files = [
        "somo_prbs_seed2.csv",
        "stiff_short_prbs_seed1.csv",
        "tip_mass_prbs_seed1.csv",
    ];
    for f in files {
        let p = dir.join(f);
        assert!(p.is_file(), "reference record {} is missing", p.display());
        let p = p.display().to_string();
        for extra in [&[][..], &["--nc1"][..]] {
            let mut args = vec![
                p.as_str(),
                "--held-before",
                "--est-range",
                "251..810",
                "--val-range",
                "811..1050",
                "--json",
            ];
            args.extend_from_slice(extra);
            let doc = json(&args);
            let n = doc["recommended"]["n"].as_u64().unwrap();
            let row = doc["orders"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["n"].as_u64() == Some(n))
                .unwrap()
                .clone();
            let val = row["val_fit"].as_f64().unwrap();
            eprintln!("{f} {extra:?}: n = {n}, val fit {val:.1} %");
            assert!(
                val >= 75.0,
                "{f} {extra:?}: {}",
                doc["recommended"]["reason"]
            );
            assert!(doc["model_val_scores"]["fit"].as_f64().unwrap() >= 75.0);
        }
    }
}
