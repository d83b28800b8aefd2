//! Steady-state speed probe (development aid): simulates `SECONDS` (default 10) of PRBS-like
//! levels from a settled SoMo finger at the default settings and prints wall time.
#![allow(clippy::unwrap_used)]
use softpid::plant::{Finger, FingerDef, Plant, SimSettings};

fn main() {
    let secs: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(10);
    let def = FingerDef::default_finger();
    let mut f = Finger::new(&def, &SimSettings::default()).unwrap();
    for _ in 0..250 {
        f.advance(27.5, 0.01).unwrap();
    }
    let mut ch = Vec::new();
    let mut acc = 0.0;
    let t0 = std::time::Instant::now();
    for k in 0..secs * 100 {
        acc += f.measure(&mut ch);
        let u = if (k / 10) % 3 == 0 { 30.0 } else { 25.0 };
        f.advance(u, 0.01).unwrap();
    }
    let el = t0.elapsed().as_secs_f64();
    println!("{:.3} ms wall per simulated s (acc {acc:.6}, {:?})", el * 1e3 / secs as f64, f.counters());
}
