//! Control benches against the python-control anchor (tests/data/reference/README.md; the
//! anchor's medians on a similar 2-core machine: root_locus_map of 1000 gains 50 ms,
//! forced_response of a 30 s closed loop 11.4 ms, margin() 23–45 ms).
//!
//! Plant G(z) = (0.9536e-3 q⁻¹ − 0.1331e-3 q⁻²)/(1 − 1.8962q⁻¹ + 0.9734q⁻²), ts = 0.01 s, with
//! the extra integrator; PID gains of control_anchor.py (148.95, 1325.45, 4.19).
//! `interactive_update` = root locus of 1000 gains + 30 s closed-loop response (3001
//! samples) + exact margins — what one edit in the UI recomputes.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use softpid::control::margins::margins;
use softpid::control::response::{closed_loop_response, thesis_ramp};
use softpid::control::{LocusProblem, Pid, PidConfig, Poly, Tf};

fn setup() -> (Tf, Tf, Vec<f64>, Vec<f64>) {
    let g = Tf::new(
        Poly::from_descending(&[0.9536e-3, -0.1331e-3]),
        Poly::from_descending(&[1.0, -1.8962, 0.9734]),
        0.01,
    )
    .expect("anchor plant");
    let l1 = Tf::integrator(0.01)
        .expect("integrator")
        .series(&g)
        .expect("L1");
    let pid = Pid::new(PidConfig::thesis(148.95, 1325.45, 4.19, 0.01)).expect("pid");
    let l = pid.tf().expect("C").series(&g).expect("C·G");
    let gains: Vec<f64> = (0..1000).map(|i| 500.0 * i as f64 / 999.0).collect();
    (l1, l, gains, thesis_ramp(0.01))
}

fn benches(c: &mut Criterion) {
    let (l1, l, gains, r) = setup();
    let p1 = LocusProblem::of_loop(&l1);
    c.bench_function("root_locus_1000_gains", |b| {
        b.iter(|| black_box(p1.locus(black_box(&gains)).expect("locus")))
    });
    c.bench_function("ultimate_point_exact", |b| {
        b.iter(|| black_box(p1.ultimate().expect("ultimate")))
    });
    c.bench_function("margins_exact_pid_loop", |b| {
        b.iter(|| black_box(margins(black_box(&l)).expect("margins")))
    });
    c.bench_function("margins_exact_l1", |b| {
        b.iter(|| black_box(margins(black_box(&l1)).expect("margins")))
    });
    c.bench_function("closed_loop_response_30s", |b| {
        b.iter(|| black_box(closed_loop_response(black_box(&l), black_box(&r)).expect("response")))
    });
    c.bench_function("interactive_update", |b| {
        b.iter(|| {
            let rl = p1.locus(&gains).expect("locus");
            let y = closed_loop_response(&l, &r).expect("response");
            let m = margins(&l).expect("margins");
            black_box((rl, y, m))
        })
    });
}

criterion_group!(control, benches);
criterion_main!(control);
