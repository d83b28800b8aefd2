//! Identification benches: one ARMAX(2,2,1,0) fit on the 550-row reference window, one
//! ARX(2,2,0) fit, and the whole order table n = 1..10 (na = nb = nc = n) × 10 trials.
//! Peers on this machine kind (tests/data/reference/README.md): statsmodels 113 ms/fit,
//! sysidentpy 3.1 ms/fit, numpy ARX 0.12 ms/fit; order table: statsmodels Powell 31.5 s,
//! sysidentpy 0.76 s. Target: ≥ 20× faster than sysidentpy run side by side (on 2026-12-12
//! sysidentpy took 2.69 ms per fit and 0.59–0.73 s per table, median 0.64 s; these benches
//! 0.100 ms and 29–33 ms on two cores, median 30.6 ms).
#![allow(clippy::unwrap_used, missing_docs)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use softpid::ident::order_table::{TableSpec, order_table};
use softpid::ident::{ArmaxSpec, ArxSpec, FitOptions};

#[path = "../tests/ident_common/mod.rs"]
mod ident_common;

fn fits(c: &mut Criterion) {
    let ds = ident_common::read_tuy(
        &ident_common::reference("ident/armax_truth_seed1.csv"),
        false,
    );
    let opts = FitOptions {
        range: Some(250..800),
        ..FitOptions::default()
    };
    c.bench_function("armax_2_2_1_0_fit_550", |b| {
        b.iter(|| {
            ArmaxSpec {
                na: 2,
                nb: 2,
                nc: 1,
                nk: 0,
            }
            .fit_with(black_box(&ds), &opts)
            .unwrap()
        })
    });
    c.bench_function("arx_2_2_0_fit_550", |b| {
        b.iter(|| {
            ArxSpec {
                na: 2,
                nb: 2,
                nk: 0,
            }
            .fit_with(black_box(&ds), &opts)
            .unwrap()
        })
    });
}

fn table(c: &mut Criterion) {
    let trials: Vec<_> = (1..=10).map(ident_common::make_record).collect();
    let spec = TableSpec {
        nk: Some(0),
        estimation: Some(250..800),
        validation: Some(800..1050),
        ..TableSpec::default()
    };
    let mut g = c.benchmark_group("order_table");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    g.bench_function("armax_n1_10_x_10_trials", |b| {
        b.iter(|| order_table(&spec, black_box(&trials), &|_| {}).unwrap())
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    g.bench_function("armax_n1_10_x_10_trials_1_thread", |b| {
        b.iter(|| one.install(|| order_table(&spec, black_box(&trials), &|_| {}).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, fits, table);
criterion_main!(benches);
