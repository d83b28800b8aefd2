//! Session and report costs on `sessions/example.json` (the thesis scenario, ≈ 0.5 MB):
//! serialising, parsing + validating, an atomic save (with fsync), and rendering the report;
//! and the two end-to-end report commands of the sessions issue, run as a user runs them
//! (the release binary, target: under 2 s each): `softpid report sessions/example.json
//! --out DIR` and `softpid run --report DIR` (the whole pipeline plus the session's steps).

use criterion::{Criterion, criterion_group, criterion_main};
use softpid::session::Session;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sessions/example.json"
    ))
    .expect("example session");
    let (s, _) = Session::from_json_str(&text, "example.json").expect("loads");
    c.bench_function("session/to_json_string", |b| {
        b.iter(|| black_box(&s).to_json_string().expect("json"))
    });
    c.bench_function("session/load_validate", |b| {
        b.iter(|| Session::from_json_str(black_box(&text), "example.json").expect("loads"))
    });
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("s.json");
    c.bench_function("session/atomic_save", |b| {
        b.iter(|| s.save(&path).expect("save"))
    });
    c.bench_function("report/render", |b| {
        b.iter(|| softpid::report::render(black_box(&s)).expect("report"))
    });
}

/// Run the softpid binary built with the bench profile; panics (a bench setup error) if it
/// fails.
fn softpid(args: &[&str]) {
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_softpid"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .expect("run softpid");
    assert!(st.success(), "softpid {args:?} failed");
}

fn commands(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("report");
    let out = out.to_str().expect("utf-8 temp path");
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/example.json");
    let mut g = c.benchmark_group("command");
    g.sample_size(10);
    g.bench_function("report_example_out_dir", |b| {
        b.iter(|| softpid(&["report", example, "--out", out]))
    });
    g.bench_function("run_report_dir", |b| {
        b.iter(|| softpid(&["run", "--report", out]))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_group! {
    name = end_to_end;
    config = Criterion::default();
    targets = commands
}
criterion_main!(benches, end_to_end);
