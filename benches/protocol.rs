//! The plant protocol's overhead (docs/architecture.md §3.11): one sample's round trip to a
//! plant process (`step` out, `sample` back, both one line of JSON over pipes) against the same
//! plant advanced in process. The test plant is `softpid plant --model` (an ARMAX(2) model: its
//! own cost is nanoseconds, so the round trip is the protocol's cost); the goal is under 50 µs
//! per sample on this 2-core machine.

use criterion::{Criterion, criterion_group, criterion_main};
use softpid::external::{ExternalOptions, PlantCommand, ProcessPlant};
use softpid::ident::Model;
use softpid::plant::Plant;
use softpid::sim::ModelPlant;
use std::hint::black_box;

const MODEL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/reference/closedloop/armax2.json"
);

fn model() -> Model {
    let text = std::fs::read_to_string(MODEL).expect("model file");
    serde_json::from_str(&text).expect("model")
}

fn bench(c: &mut Criterion) {
    let line = format!(
        "{} plant --model {MODEL} --u0 27.5 --y0 1.27",
        env!("CARGO_BIN_EXE_softpid")
    );
    let cmd = PlantCommand::parse(&line).expect("command");
    let mut plant = ProcessPlant::spawn(&cmd, &ExternalOptions::default(), 27.5).expect("spawn");
    plant.reset(Some(27.5)).expect("reset");
    let mut g = c.benchmark_group("protocol");
    let mut ch = Vec::new();
    let mut k = 0usize;
    g.bench_function("round_trip_model_plant", |b| {
        b.iter(|| {
            k += 1;
            let u = if k % 20 < 10 { 25.0 } else { 30.0 };
            plant.advance(black_box(u), 0.01).expect("step");
            black_box(plant.measure(&mut ch))
        });
    });
    let m = model();
    let mut local = ModelPlant::new(&m, 27.5, 1.27).expect("model plant");
    let mut j = 0usize;
    g.bench_function("in_process_model_plant", |b| {
        b.iter(|| {
            j += 1;
            let u = if j % 20 < 10 { 25.0 } else { 30.0 };
            local.advance(black_box(u), 0.01).expect("step");
            black_box(local.measure(&mut ch))
        });
    });
    g.finish();
    plant.close();
}

criterion_group!(benches, bench);
criterion_main!(benches);
