//! The fuzz targets' regressions, in `cargo test`: every file under `tests/data/fuzz/<target>/`
//! (inputs a fuzzer of `fuzz/fuzz_targets/` crashed on, kept after the fix, and a few nasty
//! hand-made ones) is fed to the reader that target fuzzes, read the same way (dataset CSV:
//! an optional first byte 0x01–0x07 picks the read options; finger TOML: overrides after a
//! `--set` line) and checked the same way: no panic, a refusal is one line naming the file,
//! accepted input round-trips where the format has a writer. The file's name is the name the
//! reader is given. A missing or empty directory fails the test.
//!
//! To add one: save the crashing input from `fuzz/artifacts/<target>/` (scripts/fuzz.sh) as
//! `tests/data/fuzz/<target>/<short-name>`.
#![allow(clippy::unwrap_used)]

mod common;

use std::panic::{AssertUnwindSafe, catch_unwind};

use softpid::experiment::{ReadOptions, parse_csv_str, to_csv_string};
use softpid::plant::FingerDef;
use softpid::plant::chain::Chain;
use softpid::session::Session;
use softpid::sim::Reference;

/// The files of `tests/data/fuzz/<target>/`, sorted: (file name, bytes). Fails when the
/// directory is missing or holds none.
fn inputs(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = common::data(&format!("fuzz/{target}"));
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    files.sort();
    assert!(
        !files.is_empty(),
        "no regression inputs in {}: a test that reads nothing would pass by skipping",
        dir.display()
    );
    files
}

/// Run `check` on every input of `target`; a panic or failed check names the file.
fn each_input(target: &str, check: impl Fn(&str, &[u8])) {
    let mut failures = Vec::new();
    let inputs = inputs(target);
    for (name, bytes) in &inputs {
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| check(name, bytes))) {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failures.push(format!("tests/data/fuzz/{target}/{name}: {msg}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} inputs failed:\n{}",
        failures.len(),
        inputs.len(),
        failures.join("\n")
    );
}

/// A refusal is one line naming `name`.
fn one_line_naming(msg: &str, name: &str) {
    assert!(
        !msg.contains('\n'),
        "a refusal of more than one line: {msg:?}"
    );
    assert!(
        msg.contains(name),
        "a refusal that does not name {name}: {msg:?}"
    );
}

#[test]
fn dataset_csv_regressions() {
    each_input("dataset_csv", |name, data| {
        let (opts, data) = match data.split_first() {
            Some((&b, rest)) if (1..8).contains(&b) => (
                ReadOptions {
                    held_before: b & 1 != 0,
                    ts: (b & 2 != 0).then_some(0.01),
                    warmup_s: (b & 4 != 0).then_some(0.05),
                },
                rest,
            ),
            _ => (ReadOptions::default(), data),
        };
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        match parse_csv_str(text, name, &opts) {
            Err(e) => one_line_naming(&e.to_string(), name),
            Ok(d) => {
                let written = to_csv_string(&d);
                let back = parse_csv_str(&written, "written.csv", &ReadOptions::default())
                    .unwrap_or_else(|e| panic!("does not read back once written: {e}"));
                assert_eq!(back, d, "changed on a write and read");
                assert_eq!(to_csv_string(&back), written, "a second write differs");
            }
        }
    });
}

/// An accepted finger validates and builds its chain.
fn finger_accepted(def: &FingerDef) {
    def.validate("accepted")
        .unwrap_or_else(|e| panic!("an accepted finger does not validate: {e}"));
    let chain = Chain::new(def).unwrap_or_else(|e| panic!("no chain: {e}"));
    let q = vec![0.0; chain.n];
    let _ = (chain.delta_r(&q), chain.tip_position(&q));
}

#[test]
fn finger_toml_regressions() {
    each_input("finger_toml", |name, data| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        let (toml, sets) = match text.split_once("\n--set\n") {
            Some((t, s)) => (t, s),
            None => match text.strip_prefix("--set\n") {
                Some(s) => ("", s),
                None => (text, ""),
            },
        };
        let mut def = match FingerDef::from_toml_str(toml, name) {
            Ok(d) => d,
            Err(e) => {
                one_line_naming(&e.to_string(), name);
                if sets.is_empty() {
                    return;
                }
                FingerDef::default_finger()
            }
        };
        finger_accepted(&def);
        for line in sets.lines().take(16) {
            let Some((k, v)) = line.split_once('=') else {
                continue;
            };
            let before = def.clone();
            match def.set(k.trim(), v.trim()) {
                Ok(()) => finger_accepted(&def),
                Err(e) => {
                    one_line_naming(&e.to_string(), "--set");
                    assert_eq!(def, before, "a refused override changed the finger");
                }
            }
        }
        let written = def.to_toml_string().unwrap();
        let back = FingerDef::from_toml_str(&written, "written.toml")
            .unwrap_or_else(|e| panic!("a written finger does not load: {e}"));
        assert_eq!(back, def, "changed on a write and read");
    });
}

#[test]
fn model_json_regressions() {
    each_input("model_json", |name, data| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        match softpid::cli::tune::model_from_json_str(text, name) {
            Err(e) => one_line_naming(&e.to_string(), name),
            Ok(m) => {
                let _ = softpid::control::Tf::from_model(&m);
                let written = serde_json::to_string_pretty(&m).unwrap();
                let back = softpid::cli::tune::model_from_json_str(&written, "written.json")
                    .unwrap_or_else(|e| panic!("a written model does not load: {e}"));
                assert_eq!(back, m, "changed on a write and read");
            }
        }
    });
}

#[test]
fn reference_csv_regressions() {
    each_input("reference_csv", |name, data| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        match Reference::parse_csv(text, name) {
            Err(e) => one_line_naming(&e.to_string(), name),
            Ok(r) => {
                r.validate()
                    .unwrap_or_else(|e| panic!("an accepted reference does not validate: {e}"));
                let d = r.duration();
                assert!(d.is_finite() && d > 0.0, "duration {d}");
                for k in 0..=64 {
                    let _ = r.value(d * f64::from(k) / 64.0);
                }
                let _ = r.flip_times();
            }
        }
    });
}

#[test]
fn session_load_regressions() {
    each_input("session_load", |name, data| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        match Session::from_json_str(text, name) {
            Err(e) => one_line_naming(&e.to_string(), name),
            Ok((s, _warnings)) => {
                let saved = s.to_json_string().unwrap();
                let (back, w) = Session::from_json_str(&saved, "resaved.json")
                    .unwrap_or_else(|e| panic!("a saved session does not load: {e}"));
                assert!(w.is_empty(), "warnings on a saved session: {w:?}");
                assert_eq!(back, s);
                assert_eq!(back.to_json_string().ok().as_deref(), Some(saved.as_str()));
            }
        }
    });
}
