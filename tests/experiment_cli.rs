//! `softpid experiment` end to end: good runs write the right rows; bad flags and files exit 2
//! with a sentence naming the flag, file or field, and leave an existing output untouched.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use softpid::experiment::{ReadOptions, read_csv};

fn softpid(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softpid"))
        .arg("experiment")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The reference data copied into the repository (`tests/data/reference`).
fn reference_dir() -> PathBuf {
    common::data("reference")
}

#[test]
fn default_run_writes_the_thesis_experiment() {
    let dir = tempfile::tempdir().unwrap();
    let o = softpid(&["--out", "prbs.csv"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "", "the thesis design must not warn");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.starts_with("wrote prbs.csv: 1050 rows (250 warm-up), ts = 0.01 s"),
        "{stdout}"
    );
    let d = read_csv(&dir.path().join("prbs.csv"), &ReadOptions::default()).unwrap();
    assert_eq!((d.len(), d.warmup), (1050, 250));
    assert_eq!(d.ts, 0.01);
    assert_eq!(d.channels.len(), 12, "q1..q10, tip_x, tip_y");
    assert!(d.u[..250].iter().all(|&u| u == 27.5));
    assert!(d.u[250..].iter().all(|&u| u == 25.0 || u == 30.0));
    assert_eq!(d.y[0], 0.0, "the finger starts straight");
    assert_eq!(d.meta.seed, Some(1));
    assert_eq!(d.meta.finger.as_deref(), Some("somo-finger"));
    // Rest bending at 27.5 after the warm-up, between ΔR(25) = 1.148 and ΔR(30) = 1.397.
    assert!(d.y[249] > 1.15 && d.y[249] < 1.40, "{}", d.y[249]);
}

#[test]
fn same_flags_give_identical_files() {
    let dir = tempfile::tempdir().unwrap();
    assert!(
        softpid(&["--seed", "4", "--out", "a.csv"], dir.path())
            .status
            .success()
    );
    assert!(
        softpid(&["--seed", "4", "--out", "b.csv"], dir.path())
            .status
            .success()
    );
    assert!(
        softpid(&["--seed", "5", "--out", "c.csv"], dir.path())
            .status
            .success()
    );
    let read = |n: &str| std::fs::read(dir.path().join(n)).unwrap();
    assert_eq!(read("a.csv"), read("b.csv"));
    assert_ne!(read("a.csv"), read("c.csv"));
}

#[test]
fn mls_design_with_mat_output() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "--kind",
        "mls",
        "--register-length",
        "5",
        "--hold",
        "0.05",
        "--warmup",
        "1",
        "--out",
        "m.mat",
    ];
    let o = softpid(&args, dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let f =
        matfile::MatFile::parse(std::fs::File::open(dir.path().join("m.mat")).unwrap()).unwrap();
    let u = f.find_by_name("u").unwrap();
    assert_eq!(u.size(), &vec![100 + 31 * 5, 1]);
    let matfile::NumericData::Double { real, .. } = u.data() else {
        panic!("u is not double");
    };
    let high = real[100..].iter().filter(|&&v| v == 30.0).count();
    assert_eq!(high, 16 * 5, "2^(n-1) ones per MLS period");
    assert!(f.find_by_name("channels").is_some());
}

#[test]
fn format_flag_overrides_the_extension() {
    let dir = tempfile::tempdir().unwrap();
    let o = softpid(
        &["--duration", "1", "--format", "mat", "--out", "x.csv"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(dir.path().join("x.csv")).unwrap();
    assert!(bytes.starts_with(b"MATLAB 5.0 MAT-file"));
}

#[test]
fn design_warnings_go_to_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let o = softpid(
        &["--hold", "0.5", "--duration", "5", "--out", "slow.csv"],
        dir.path(),
    );
    assert!(o.status.success());
    let e = stderr(&o);
    assert!(e.contains("warning: hold 0.5 s is long"), "{e}");
    assert!(e.contains("switches level"), "{e}");
    let o = softpid(
        &[
            "--set",
            "actuation.u_min=0",
            "--set",
            "actuation.u_max=28",
            "--out",
            "sat.csv",
        ],
        dir.path(),
    );
    // A level outside the finger's input range is refused with the numbers, nothing written.
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--high: `high` = 30 lies outside the plant's input range 0–28"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("sat.csv").exists());
}

#[test]
fn set_overrides_a_finger_field() {
    let dir = tempfile::tempdir().unwrap();
    assert!(
        softpid(&["--duration", "1", "--out", "a.csv"], dir.path())
            .status
            .success()
    );
    let o = softpid(
        &[
            "--duration",
            "1",
            "--set",
            "joints.stiffness=250",
            "--out",
            "b.csv",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let a = read_csv(&dir.path().join("a.csv"), &ReadOptions::default()).unwrap();
    let b = read_csv(&dir.path().join("b.csv"), &ReadOptions::default()).unwrap();
    assert!(b.y[249] < a.y[249], "a stiffer finger bends less");
    assert!(
        b.meta
            .finger
            .unwrap()
            .contains("--set joints.stiffness=250")
    );
}

#[test]
fn replays_the_reference_prbs_input_with_held_before() {
    let r = reference_dir();
    let dir = tempfile::tempdir().unwrap();
    let src = r.join("finger/prbs_seed1.csv");
    let o = softpid(
        &[
            "--input-from",
            src.to_str().unwrap(),
            "--held-before",
            "--warmup",
            "2.5",
            "--out",
            "r.csv",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let d = read_csv(&dir.path().join("r.csv"), &ReadOptions::default()).unwrap();
    let raw = read_csv(&src, &ReadOptions::default()).unwrap();
    assert_eq!((d.len(), d.warmup), (1050, 250));
    assert_eq!(d.u[..], raw.u[1..], "the input is shifted one row earlier");
    // NRMSE fit of ΔR against PyBullet for t ≥ 2.5 s (the plant's acceptance is ≥ 97 %).
    let (y, yr) = (&d.y[250..], &raw.y[250..1050]);
    let mean = yr.iter().sum::<f64>() / yr.len() as f64;
    let num: f64 = y
        .iter()
        .zip(yr)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let den: f64 = yr.iter().map(|b| (b - mean).powi(2)).sum::<f64>().sqrt();
    let fit = 100.0 * (1.0 - num / den);
    assert!(fit > 95.0, "fit {fit:.2} %");
}

#[test]
fn replay_of_a_small_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rec: String = std::iter::once("t,u,y\n".to_string())
        .chain((0..50).map(|k| {
            format!(
                "{},{},0\n",
                k as f64 * 0.02,
                if k % 10 < 5 { 25 } else { 30 }
            )
        }))
        .collect();
    std::fs::write(dir.path().join("rec.csv"), rec).unwrap();
    let o = softpid(&["--input-from", "rec.csv", "--out", "out.csv"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let d = read_csv(&dir.path().join("out.csv"), &ReadOptions::default()).unwrap();
    assert_eq!((d.len(), d.ts, d.warmup), (50, 0.02, 0));
    assert!(d.meta.design.unwrap().contains("rec.csv"));
}

/// Runs `args` expecting exit code 2 and a message containing every `needle`; an existing
/// output file must survive untouched.
fn rejects(args: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("keep.csv"), "old").unwrap();
    let mut full = args.to_vec();
    if !args.contains(&"--out") {
        full.extend(["--out", "keep.csv"]);
    }
    let o = softpid(&full, dir.path());
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    for n in needles {
        assert!(e.contains(n), "{args:?}: expected `{n}` in: {e}");
    }
    assert_eq!(
        std::fs::read_to_string(dir.path().join("keep.csv")).unwrap(),
        "old",
        "{args:?}"
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "no stray files: {names:?}");
}

#[test]
fn bad_design_flags_exit_2_naming_the_flag() {
    rejects(&["--hold", "-0.1"], &["--hold", "must be positive"]);
    rejects(
        &["--hold", "0.015"],
        &["--hold", "whole multiple of the sample time ts = 0.01 s"],
    );
    rejects(&["--ts", "0"], &["--ts", "must be positive"]);
    rejects(
        &["--low", "30", "--high", "25"],
        &["--low/--high", "must be below"],
    );
    rejects(&["--warmup", "-1"], &["--warmup", "must not be negative"]);
    rejects(&["--duration", "1e12"], &["--duration", "samples"]);
    rejects(
        &["--kind", "mls", "--register-length", "40"],
        &["--register-length", "between 2 and 31"],
    );
    rejects(
        &["--register-length", "5"],
        &["--register-length applies to --kind mls"],
    );
    rejects(
        &["--kind", "mls", "--seed", "3"],
        &["--seed applies to --kind random"],
    );
    rejects(&["--kind", "sine"], &["invalid value 'sine'", "--kind"]);
    rejects(&["--hold", "abc"], &["invalid value 'abc'", "--hold"]);
}

#[test]
fn bad_finger_input_exits_2_naming_the_field_or_file() {
    rejects(
        &["--finger", "missing.toml"],
        &["missing.toml", "cannot read"],
    );
    rejects(
        &["--set", "joints.stiffness"],
        &["--set joints.stiffness", "KEY=VALUE"],
    );
    rejects(&["--set", "joints.stiffness=-5"], &["joints.stiffness"]);
    rejects(&["--set", "links.nonsense=1"], &["nonsense"]);
    // An untagged value (one number or a list per joint) is refused in words, never with
    // serde's "did not match any variant of untagged enum".
    let dir = tempfile::tempdir().unwrap();
    let o = softpid(
        &["--set", "joints.friction=abc", "--out", "x.csv"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains(
            "--set joints.friction: expected one number for every joint or a list of 10 numbers (links.count), found `abc`"
        ),
        "{e}"
    );
    assert!(!e.contains("untagged") && !e.contains("variant"), "{e}");
    rejects(
        &["--set", "environment.orientation=[1, 2]"],
        &["--set environment.orientation", "an angle in degrees"],
    );
}

#[test]
fn bad_replay_input_exits_2_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t,u,y\n0,1,0\n0.01,oops,0\n").unwrap();
    rejects(
        &["--input-from", bad.to_str().unwrap()],
        &["bad.csv:3:", "`oops` is not a number"],
    );
    rejects(&["--input-from", "nope.csv"], &["nope.csv", "cannot read"]);
    rejects(&["--held-before"], &["--input-from"]);
    rejects(
        &["--input-from", bad.to_str().unwrap(), "--hold", "0.2"],
        &["cannot be used with"],
    );
    let steps = reference_dir().join("finger/steps.csv");
    rejects(
        &["--input-from", steps.to_str().unwrap()],
        &["steps.csv:1:", "static map"],
    );
}

#[test]
fn bad_output_path_exits_2_before_simulating() {
    rejects(
        &["--out", "no/such/dir/x.csv"],
        &["--out no/such/dir/x.csv", "does not exist"],
    );
    rejects(&["--out", "."], &["is a directory"]);
}

#[test]
fn replay_of_a_file_without_time_needs_ts() {
    let dir = tempfile::tempdir().unwrap();
    let rec: String = std::iter::once("u,y\n".to_string())
        .chain((0..30).map(|k| format!("{},0\n", if k % 6 < 3 { 25 } else { 30 })))
        .collect();
    std::fs::write(dir.path().join("not.csv"), &rec).unwrap();
    let o = softpid(
        &["--input-from", "not.csv", "--ts", "0.02", "--out", "o.csv"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let d = read_csv(&dir.path().join("o.csv"), &ReadOptions::default()).unwrap();
    assert_eq!((d.len(), d.ts), (30, 0.02));
    assert_eq!(d.meta.design.unwrap(), "replay of the input of not.csv");
    std::fs::write(dir.path().join("keep_rec.csv"), &rec).unwrap();
    rejects(
        &[
            "--input-from",
            dir.path().join("keep_rec.csv").to_str().unwrap(),
        ],
        &["keep_rec.csv:1:", "no `t` column", "--ts"],
    );
}
