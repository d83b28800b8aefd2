//! Shared helpers of the `ident_*` integration tests (and the ident bench): a tiny `t,u,y`
//! CSV reader, the reference ARMAX truth, its Cramér–Rao bound, and a seeded record generator
//! with the reference design (25/30 random binary, 10-sample hold, σ_e = 0.00559).
#![allow(dead_code, clippy::unwrap_used, missing_docs)]

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use softpid::experiment::Dataset;
use softpid::ident::{Model, Structure};

pub const SIGMA_E: f64 = 0.00559;
pub const A_TRUE: [f64; 3] = [1.0, -1.498, 0.728];
pub const B_TRUE: [f64; 2] = [0.0065, 0.0053];
pub const C_TRUE: [f64; 2] = [1.0, 0.945];
/// θ = (a1, a2, b0, b1, c1).
pub const THETA_TRUE: [f64; 5] = [-1.498, 0.728, 0.0065, 0.0053, 0.945];
/// crb.csv, seeds 1..200, known offset, inv(mean F).
pub const CRB_KNOWN: [f64; 5] = [0.0138207, 0.0114258, 0.000167207, 0.00018603, 0.0140793];
/// crb.csv, seeds 1..200, unknown offset (detrended data), inv(mean F).
pub const CRB_UNKNOWN: [f64; 5] = [0.0142864, 0.012033, 0.000191264, 0.00020886, 0.0140819];
pub const PNAMES: [&str; 5] = ["a1", "a2", "b0", "b1", "c1"];

#[path = "../common/mod.rs"]
mod common;

#[allow(unused_imports)] // each test binary uses some of them
pub use common::{data, reference};

/// Read a `t,u,y[,…]` CSV (header line first) into a dataset; `held_before` shifts u one row
/// earlier and drops the last row, as `--held-before` (`experiment::read_csv`) does.
pub fn read_tuy(path: &Path, held_before: bool) -> Dataset {
    let text = std::fs::read_to_string(path).unwrap();
    let mut t = Vec::new();
    let mut u = Vec::new();
    let mut y = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|s| s.trim().parse().unwrap()).collect();
        t.push(f[0]);
        u.push(f[1]);
        y.push(f[2]);
    }
    if held_before {
        u.remove(0);
        t.pop();
        y.pop();
    }
    let ts = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let mut d = Dataset::new(ts, u, y).unwrap();
    d.t = t;
    d
}

pub fn truth() -> Model {
    let mut m = Model::from_polynomials(
        Structure::Armax,
        0.01,
        0,
        A_TRUE.to_vec(),
        B_TRUE.to_vec(),
        C_TRUE.to_vec(),
    )
    .unwrap();
    m.noise_variance = SIGMA_E * SIGMA_E;
    m
}

/// One record of the reference design: 250 warm-up rows at 27.5, then 25/30 random binary
/// levels held 10 samples; deterministic part stationary from the start, noise C/A e from
/// rest; 1050 rows, warmup = 250.
pub fn make_record(seed: u64) -> Dataset {
    make_record_with(seed, &A_TRUE, &B_TRUE, &C_TRUE, 0, SIGMA_E)
}

pub fn make_record_with(
    seed: u64,
    a: &[f64],
    b: &[f64],
    c: &[f64],
    nk: usize,
    sigma: f64,
) -> Dataset {
    let n_total = 1050;
    let n_warm = 250;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut u = vec![27.5; n_total];
    let mut level = 27.5;
    for (k, v) in u.iter_mut().enumerate().skip(n_warm) {
        if (k - n_warm) % 10 == 0 {
            level = if rng.random_bool(0.5) { 30.0 } else { 25.0 };
        }
        *v = level;
    }
    let normal = Normal::new(0.0, sigma.max(1e-300)).unwrap();
    let e: Vec<f64> = (0..n_total)
        .map(|_| {
            if sigma > 0.0 {
                normal.sample(&mut rng)
            } else {
                0.0
            }
        })
        .collect();
    let gain = b.iter().sum::<f64>() / a.iter().sum::<f64>();
    let y0 = gain * 27.5;
    let na = a.len() - 1;
    let mut ydet = vec![0.0; n_total];
    let mut v = vec![0.0; n_total];
    for t in 0..n_total {
        let mut yd = 0.0;
        for (j, bj) in b.iter().enumerate() {
            let s = t as isize - (nk + j) as isize;
            yd += bj * if s >= 0 { u[s as usize] } else { 27.5 };
        }
        let mut vv = 0.0;
        for (k, ck) in c.iter().enumerate() {
            if t >= k {
                vv += ck * e[t - k];
            }
        }
        for i in 1..=na {
            yd -= a[i] * if t >= i { ydet[t - i] } else { y0 };
            if t >= i {
                vv -= a[i] * v[t - i];
            }
        }
        ydet[t] = yd;
        v[t] = vv;
    }
    let y: Vec<f64> = ydet.iter().zip(&v).map(|(a, b)| a + b).collect();
    let mut d = Dataset::new(0.01, u, y).unwrap();
    d.warmup = n_warm;
    d
}
