//! Helpers shared by the integration tests: the reference files of `tests/data/reference`
//! (provenance in its README) and the fit criterion used to compare signals.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::PathBuf;

/// Path of a file under `tests/data/reference/`; panics naming it when it is missing.
pub fn reference(rel: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/reference")
        .join(rel);
    assert!(p.is_file(), "reference file {} is missing", p.display());
    p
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
