//! Experiment-side costs: sampling the thesis design, its Welch spectrum, and the CSV / MAT
//! I/O of a thesis-sized finger dataset (1050 rows, t, u, y + 12 channels).

use criterion::{Criterion, criterion_group, criterion_main};
use softpid::experiment::{
    Channel, Dataset, PrbsDesign, ReadOptions, parse_csv_str, to_csv_string, to_mat_bytes,
};
use std::hint::black_box;

fn dataset() -> Dataset {
    let design = PrbsDesign::default();
    let u = design.samples().expect("design");
    let y: Vec<f64> = (0..u.len())
        .map(|k| (k as f64 * 0.0371).sin() * 1.3)
        .collect();
    let mut d = Dataset::new(design.ts, u, y).expect("dataset");
    for j in 0..12 {
        d.channels.push(Channel {
            name: format!("q{}", j + 1),
            values: (0..d.len())
                .map(|k| ((k * (j + 3)) as f64 * 1e-3).cos() / 7.0)
                .collect(),
        });
    }
    d.warmup = 250;
    d
}

fn bench(c: &mut Criterion) {
    let design = PrbsDesign::default();
    c.bench_function("thesis_design_samples", |b| {
        b.iter(|| black_box(&design).samples().expect("samples"))
    });
    c.bench_function("thesis_design_spectrum", |b| {
        b.iter(|| black_box(&design).spectrum().expect("spectrum"))
    });
    let d = dataset();
    let text = to_csv_string(&d);
    c.bench_function("csv_write_1050x15", |b| {
        b.iter(|| to_csv_string(black_box(&d)))
    });
    c.bench_function("csv_parse_1050x15", |b| {
        b.iter(|| {
            parse_csv_str(black_box(&text), "bench.csv", &ReadOptions::default()).expect("parse")
        })
    });
    c.bench_function("mat_write_1050x15", |b| {
        b.iter(|| to_mat_bytes(black_box(&d)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
