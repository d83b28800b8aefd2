//! Finger simulation speed: simulated seconds per wall second at the default settings (the
//! trapezoidal rule at 1.25 ms, or finer by the first-mode rule, after a 0.3 s fine start), for
//! N = 5, 10, 20, 40 segments of the same finger.
//!
//! Each iteration simulates 1 s (100 samples of 10 ms) of the thesis PRBS levels (25/30,
//! 0.1 s hold) from a settled finger, so the fine start phase is not part of the steady-state
//! figure; `prbs_record_10_5_s` times the whole reference record from the straight start,
//! fine start included. Criterion reports the time per iteration; wall s per simulated s is
//! that time divided by the simulated duration.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use softpid::plant::{Finger, FingerDef, Plant, SimSettings};
use std::hint::black_box;

fn prbs_levels(n: usize) -> Vec<f64> {
    // Deterministic pseudo-random 25/30 levels held for 10 samples (a small LCG, seed 1).
    let mut x: u64 = 1;
    (0..n)
        .map(|k| {
            if k % 10 == 0 {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
            }
            if (x >> 33) & 1 == 1 { 30.0 } else { 25.0 }
        })
        .collect()
}

/// Measure and advance through the inputs `u` (10 ms samples); the sum of the outputs.
fn play(f: &mut Finger, u: &[f64]) -> f64 {
    let mut ch = Vec::new();
    let mut acc = 0.0;
    for &uk in u {
        acc += f.measure(&mut ch);
        f.advance(uk, 0.01).expect("advance");
    }
    black_box(acc)
}

fn settled(def: &FingerDef) -> Finger {
    let s = SimSettings::default();
    let mut f = Finger::new(def, &s).expect("finger");
    for _ in 0..250 {
        f.advance(27.5, 0.01).expect("advance");
    }
    f
}

fn bench_steady(c: &mut Criterion) {
    let mut g = c.benchmark_group("finger_1s_default");
    g.sample_size(20);
    let u = prbs_levels(100);
    for n in [5usize, 10, 20, 40] {
        let mut def = FingerDef::default_finger();
        def.set("links.count", &n.to_string()).expect("count");
        // SoMo scales stiffness with N to keep the finger's overall stiffness.
        def.set("joints.stiffness", &format!("{}", 168.8 * n as f64 / 10.0))
            .expect("stiffness");
        def.set("links.length", &format!("{}", 2.0 / n as f64))
            .expect("length");
        let start = settled(&def);
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter_batched_ref(
                || start.clone(),
                |f| play(f, &u),
                criterion::BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

fn bench_record(c: &mut Criterion) {
    let mut g = c.benchmark_group("finger_record");
    g.sample_size(10);
    let mut u = vec![27.5; 250];
    u.extend(prbs_levels(800));
    let def = FingerDef::default_finger();
    g.bench_function("prbs_record_10_5_s", |b| {
        b.iter(|| {
            let mut f = Finger::new(&def, &SimSettings::default()).expect("finger");
            play(&mut f, &u)
        })
    });
    g.finish();
}

criterion_group!(benches, bench_steady, bench_record);
criterion_main!(benches);
