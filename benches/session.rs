//! Session and report costs on `sessions/example.json` (the thesis scenario, ≈ 0.5 MB):
//! serialising, parsing + validating, an atomic save (with fsync), and rendering the report.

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

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
