#![allow(clippy::unwrap_used)]
mod ident_common;
use ident_common::*;
use softpid::ident::order_table::TableSpec;
#[test]
#[ignore]
fn scratch() {
    let trials: Vec<_> = (1..=10).map(make_record).collect();
    let spec = TableSpec {
        nk: Some(0),
        estimation: Some(250..800),
        ..TableSpec::default()
    };
    let mut total = 0.0;
    for n in 1..=10 {
        let t0 = std::time::Instant::now();
        let mut it = 0;
        let mut nc = 0;
        for ds in &trials {
            let m = spec.fit(n, 0, ds).unwrap();
            let e = m.estimation.unwrap();
            it += e.iterations;
            if !e.converged {
                nc += 1;
            }
        }
        let dt = t0.elapsed().as_secs_f64();
        total += dt;
        eprintln!(
            "n={n}: {:.1} ms per fit, mean iters {:.1}, not converged {nc}",
            dt * 100.0,
            it as f64 / 10.0
        );
    }
    eprintln!("total {total:.3} s");
}
