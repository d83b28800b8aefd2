//! Helpers shared by the integration tests. This is the one place that locates test data:
//! [`data`] (any file under `tests/data/`), [`reference`] (`tests/data/reference/`, provenance
//! in its README) and the reference closed-loop models ([`closedloop`],
//! [`closedloop_model`]); a missing file is a failure naming it. The domain helpers
//! (`tests/*_common`) include this module and call it. Also here: the fit criterion used to
//! compare signals, the skip rule for optional tools and the C compile-and-run harness.
#![allow(dead_code, clippy::unwrap_used)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The repository root (`CARGO_MANIFEST_DIR`).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Path of a file (or directory) under `tests/data/`; panics naming it when it is missing.
pub fn data(rel: &str) -> PathBuf {
    let p = root().join("tests/data").join(rel);
    assert!(p.exists(), "test data file {} is missing", p.display());
    p
}

/// Path of a file under `tests/data/reference/`; panics naming it when it is missing.
pub fn reference(rel: &str) -> PathBuf {
    let p = data("reference").join(rel);
    assert!(p.is_file(), "reference file {} is missing", p.display());
    p
}

/// Path of the reference closed-loop model `tests/data/reference/closedloop/NAME.json`
/// (model-file shape plus a `note` key, which the loader ignores).
pub fn closedloop(name: &str) -> PathBuf {
    reference(&format!("closedloop/{name}.json"))
}

/// The reference closed-loop model `NAME`, loaded and validated as `softpid tune --model`
/// loads a model file.
pub fn closedloop_model(name: &str) -> softpid::ident::Model {
    softpid::cli::tune::load_model(&closedloop(name)).unwrap()
}

/// A numeric CSV file with a header: (column names, rows).
pub fn read_table(rel: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(reference(rel)).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// One column of a table by name.
pub fn column(table: &(Vec<String>, Vec<Vec<f64>>), name: &str) -> Vec<f64> {
    let i = table.0.iter().position(|h| h == name).unwrap();
    table.1.iter().map(|r| r[i]).collect()
}

/// NRMSE fit in percent (MATLAB `compare`): 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖).
pub fn fit_percent(y: &[f64], yhat: &[f64]) -> f64 {
    assert_eq!(y.len(), yhat.len());
    let m = y.iter().sum::<f64>() / y.len() as f64;
    let e: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b).powi(2)).sum();
    let d: f64 = y.iter().map(|a| (a - m).powi(2)).sum();
    100.0 * (1.0 - (e / d).sqrt())
}

/// Whether a test may go on without `tool` (tmux, chromium, cc): outside CI it prints
/// `SKIPPED: <why>` and returns `false`, so the test returns early and says why; under CI
/// (`CI` set and not "false"/"0") a missing tool is a failure — CI installs every tool in
/// `.ci/run`, so a test never passes there without running.
pub fn tool_present_or_skip(present: bool, tool: &str, why: &str) -> bool {
    if present {
        return true;
    }
    let ci = std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0");
    assert!(
        !ci,
        "{tool} is required under CI ({why}); .ci/run installs it — install it and rerun"
    );
    println!("SKIPPED: {tool} is not installed; {why}");
    false
}

/// A `main` for a generated `softpid_controller.c`: reads `bumpless u0 e0`, then `r y` pairs
/// on stdin, and prints each `softpid_pid_step` output with 17 significant digits.
pub const C_HARNESS: &str = r#"
#include <stdio.h>
int main(int argc, char **argv)
{
    softpid_pid_state s;
    double r, y, u0, e0;
    int bumpless;
    if (scanf("%d %lf %lf", &bumpless, &u0, &e0) != 3) return 3;
    if (bumpless) softpid_pid_bumpless(&s, u0, e0); else softpid_pid_init(&s);
    while (scanf("%lf %lf", &r, &y) == 2) printf("%.17g\n", softpid_pid_step(&s, r, y));
    (void)argc; (void)argv;
    return 0;
}
"#;

/// Compile the controller source `c` with [`C_HARNESS`] in `dir` (`cc -std=c99 -O2 -Wall
/// -Wextra -Werror -ffp-contract=off … -lm`); panics with the compiler's message on failure.
pub fn compile_controller(dir: &Path, c: &str) -> PathBuf {
    let src = dir.join("pid.c");
    let exe = dir.join("pid");
    std::fs::write(&src, format!("{c}\n{C_HARNESS}")).unwrap();
    let out = Command::new("cc")
        .args([
            "-std=c99",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-ffp-contract=off",
            "-o",
        ])
        .arg(&exe)
        .arg(&src)
        .arg("-lm")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// Run a [`compile_controller`] executable on `signal` ((r, y) pairs), bumpless from
/// `(u0, e0)` when given; the controller outputs u_k.
pub fn run_controller(exe: &Path, bumpless: Option<(f64, f64)>, signal: &[(f64, f64)]) -> Vec<f64> {
    let (b, u0, e0) = bumpless.map_or((0, 0.0, 0.0), |(u, e)| (1, u, e));
    let mut input = format!("{b} {u0:?} {e0:?}\n");
    for (r, y) in signal {
        input.push_str(&format!("{r:?} {y:?}\n"));
    }
    let mut child = Command::new(exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect()
}

/// Select the field `id` of the app's current step, as ↑/↓ would.
pub fn select(a: &mut softpid::app::App, id: softpid::app::FieldId) {
    let i = a.fields(a.step).iter().position(|f| f.id == id).unwrap();
    a.apply(softpid::app::Action::Select(i));
}

/// Replace the open prompt's text with `text`, typed key by key, then Enter.
pub fn type_into(a: &mut softpid::app::App, text: &str) {
    let p = a.prompt.as_mut().unwrap();
    p.set_text("");
    for c in text.chars() {
        a.apply(softpid::app::Action::Input(c));
    }
    a.apply(softpid::app::Action::Activate);
}
