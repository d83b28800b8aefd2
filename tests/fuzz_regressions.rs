//! The fuzz targets' regressions, in `cargo test`: every file under `tests/data/fuzz/<target>/`
//! (inputs a fuzzer of `fuzz/fuzz_targets/` crashed on, kept after the fix, and a few nasty
//! hand-made ones) is fed to the reader that target fuzzes, read the same way (dataset CSV:
//! an optional first byte 0x01–0x07 picks the read options; finger TOML: overrides after a
//! `--set` line) and checked by the same oracle (`fuzz/oracles.rs`, one implementation for both): no panic, a refusal is one line naming the file,
//! accepted input round-trips where the format has a writer. The file's name is the name the
//! reader is given. A missing or empty directory fails the test.
//!
//! To add one: save the crashing input from `fuzz/artifacts/<target>/` (scripts/fuzz.sh) as
//! `tests/data/fuzz/<target>/<short-name>`.
#![allow(clippy::unwrap_used)]

mod common;
#[path = "../fuzz/oracles.rs"]
mod oracles;

use std::panic::{AssertUnwindSafe, catch_unwind};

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

#[test]
fn dataset_csv_regressions() {
    each_input("dataset_csv", oracles::dataset_csv);
}

#[test]
fn finger_toml_regressions() {
    each_input("finger_toml", oracles::finger_toml);
}

#[test]
fn model_json_regressions() {
    each_input("model_json", oracles::model_json);
}

#[test]
fn reference_csv_regressions() {
    each_input("reference_csv", oracles::reference_csv);
}

#[test]
fn session_load_regressions() {
    each_input("session_load", oracles::session_load);
}
