//! PRBS designs: the LFSR table is primitive, MLS period and balance, the random sequence
//! honours hold time and levels, validation names the field, determinism per seed.
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use softpid::experiment::{DesignError, Lfsr, PrbsDesign, PrbsKind, lfsr_taps};

/// (a · b) mod p over GF(2), polynomials as bit masks, deg p = n ≤ 31.
fn mulmod(a: u64, b: u64, p: u64, n: u32) -> u64 {
    let mut r = 0u64;
    let mut a = a;
    let mut b = b;
    while b != 0 {
        if b & 1 == 1 {
            r ^= a;
        }
        b >>= 1;
        a <<= 1;
        if a >> n & 1 == 1 {
            a ^= p;
        }
    }
    r
}

/// x^e mod p.
fn xpow(e: u64, p: u64, n: u32) -> u64 {
    let mut result = 1u64;
    let mut base = 2u64; // x
    let mut e = e;
    while e > 0 {
        if e & 1 == 1 {
            result = mulmod(result, base, p, n);
        }
        base = mulmod(base, base, p, n);
        e >>= 1;
    }
    result
}

fn prime_factors(mut m: u64) -> Vec<u64> {
    let mut f = Vec::new();
    let mut d = 2;
    while d * d <= m {
        if m.is_multiple_of(d) {
            f.push(d);
            while m.is_multiple_of(d) {
                m /= d;
            }
        }
        d += 1;
    }
    if m > 1 {
        f.push(m);
    }
    f
}

#[test]
fn every_tabulated_feedback_polynomial_is_primitive() {
    for n in 2..=31u32 {
        let taps = lfsr_taps(n).unwrap();
        assert_eq!(taps[0], n);
        let p = taps.iter().fold(1u64, |p, &t| p | 1 << t);
        let order = (1u64 << n) - 1;
        assert_eq!(xpow(order, p, n), 1, "n = {n}: x^(2^n-1) != 1");
        for q in prime_factors(order) {
            assert_ne!(
                xpow(order / q, p, n),
                1,
                "n = {n}: order divides (2^n-1)/{q}"
            );
        }
    }
    assert!(lfsr_taps(1).is_none() && lfsr_taps(32).is_none());
}

fn period_and_ones(n: u32) -> (u64, u64) {
    let mut l = Lfsr::new(n).unwrap();
    let first: Vec<bool> = l.clone().take(n as usize).collect();
    let mut ones = 0u64;
    let mut k = 0u64;
    loop {
        ones += u64::from(l.next().unwrap());
        k += 1;
        let window: Vec<bool> = l.clone().take(n as usize).collect();
        if window == first {
            return (k, ones);
        }
        assert!(k <= 1 << n, "no period found");
    }
}

#[test]
fn lfsr_has_full_period_and_balance_up_to_n_16() {
    for n in 2..=16 {
        let (period, ones) = period_and_ones(n);
        assert_eq!(period, (1 << n) - 1, "n = {n}");
        assert_eq!(ones, 1 << (n - 1), "n = {n}");
    }
}

#[test]
fn mls_design_of_register_length_31_is_accepted() {
    let d = PrbsDesign {
        duration: 1.0,
        ..PrbsDesign::mls(31, 0.01, 0.0, 1.0)
    };
    assert_eq!(d.samples().unwrap().len(), 350);
    assert_eq!(Lfsr::new(31).unwrap().period(), (1 << 31) - 1);
}

#[test]
fn default_is_the_thesis_design() {
    let d = PrbsDesign::default();
    assert_eq!(
        (
            d.low,
            d.high,
            d.hold,
            d.duration,
            d.warmup,
            d.warmup_level,
            d.ts
        ),
        (25.0, 30.0, 0.1, 8.0, 2.5, 27.5, 0.01)
    );
    assert_eq!(d.total_samples().unwrap(), 1050);
    assert_eq!(d.blocks().unwrap().len(), 80);
}

#[test]
fn different_seeds_give_different_sequences() {
    let a = PrbsDesign::default().blocks().unwrap();
    let b = PrbsDesign {
        kind: PrbsKind::Random { seed: 2 },
        ..PrbsDesign::default()
    }
    .blocks()
    .unwrap();
    assert_ne!(a, b);
}

#[test]
fn the_random_sequence_is_stable_across_versions() {
    // Pins the seeded sequence: a change here changes every recorded experiment.
    let bits: String = PrbsDesign::default()
        .blocks()
        .unwrap()
        .iter()
        .take(32)
        .map(|&b| if b { '1' } else { '0' })
        .collect();
    assert_eq!(bits, "10100100101100100101001110100000");
}

#[test]
fn invalid_designs_name_the_field() {
    let d = PrbsDesign::default;
    let cases = [
        (
            PrbsDesign { hold: -0.1, ..d() },
            "`hold` = -0.1 s must be positive",
        ),
        (PrbsDesign { ts: 0.0, ..d() }, "`ts` = 0 s must be positive"),
        (
            PrbsDesign {
                duration: f64::NAN,
                ..d()
            },
            "`duration` = NaN is not a finite number",
        ),
        (
            PrbsDesign {
                warmup: -1.0,
                ..d()
            },
            "`warmup` = -1 s must not be negative",
        ),
        (
            PrbsDesign { low: 30.0, ..d() },
            "`low` = 30 must be below `high` = 30",
        ),
        (
            PrbsDesign {
                warmup: 2.505,
                ..d()
            },
            "`warmup` = 2.505 s is not a whole multiple of the sample time ts = 0.01 s",
        ),
        (
            PrbsDesign { hold: 0.001, ..d() },
            "`hold` = 0.001 s is not a whole multiple of the sample time ts = 0.01 s",
        ),
        (
            PrbsDesign {
                kind: PrbsKind::Mls {
                    register_length: 40,
                },
                ..d()
            },
            "`register_length` = 40 must be between 2 and 31",
        ),
    ];
    for (design, msg) in cases {
        assert_eq!(design.validate().unwrap_err().to_string(), msg);
        assert!(design.samples().is_err());
    }
    let huge = PrbsDesign {
        duration: 1e9,
        ..d()
    };
    assert!(matches!(
        huge.validate(),
        Err(DesignError::TooManySamples { .. })
    ));
}

#[test]
fn zero_warmup_is_allowed() {
    let d = PrbsDesign {
        warmup: 0.0,
        ..PrbsDesign::default()
    };
    assert_eq!(d.samples().unwrap().len(), 800);
}

#[test]
fn duration_not_a_multiple_of_hold_cuts_the_last_block() {
    let d = PrbsDesign {
        duration: 0.25,
        warmup: 0.0,
        ..PrbsDesign::default()
    };
    assert_eq!(d.blocks().unwrap().len(), 3);
    assert_eq!(d.samples().unwrap().len(), 25);
}

/// Lengths of the runs of equal values.
fn runs(u: &[f64]) -> Vec<usize> {
    let mut r = Vec::new();
    let mut len = 1;
    for k in 1..u.len() {
        if u[k] == u[k - 1] {
            len += 1;
        } else {
            r.push(len);
            len = 1;
        }
    }
    r.push(len);
    r
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn lfsr_period_is_2n_minus_1_with_balance(n in 2u32..=14) {
        let (period, ones) = period_and_ones(n);
        prop_assert_eq!(period, (1u64 << n) - 1);
        prop_assert_eq!(ones, 1u64 << (n - 1));
        prop_assert_eq!(period - ones, (1u64 << (n - 1)) - 1);
    }

    #[test]
    fn mls_design_period_and_balance_on_the_grid(n in 2u32..=9, hold_k in 1usize..5, periods in 1usize..3) {
        let clock = hold_k as f64 * 0.01;
        let one = PrbsDesign::mls(n, clock, 25.0, 30.0);
        let d = PrbsDesign { duration: one.duration * periods as f64, ..one };
        let u = d.excitation().unwrap();
        let p = ((1usize << n) - 1) * hold_k;
        prop_assert_eq!(u.len(), p * periods);
        for k in p..u.len() {
            prop_assert_eq!(u[k], u[k - p]);
        }
        let high = u[..p].iter().filter(|&&v| v == 30.0).count();
        prop_assert_eq!(high, (1usize << (n - 1)) * hold_k);
        prop_assert_eq!(p - high, ((1usize << (n - 1)) - 1) * hold_k);
    }

    #[test]
    fn random_sequence_honours_hold_and_levels(
        seed in any::<u64>(),
        hold_k in 1usize..20,
        blocks in 1usize..60,
        warm_k in 0usize..30,
        low in -50.0..50.0f64,
        gap in 0.1..20.0f64,
    ) {
        let ts = 0.01;
        let d = PrbsDesign {
            kind: PrbsKind::Random { seed },
            low,
            high: low + gap,
            hold: hold_k as f64 * ts,
            duration: (hold_k * blocks) as f64 * ts,
            warmup: warm_k as f64 * ts,
            warmup_level: low + gap / 2.0,
            ts,
        };
        let u = d.samples().unwrap();
        prop_assert_eq!(u.len(), warm_k + hold_k * blocks);
        prop_assert!(u[..warm_k].iter().all(|&v| v == d.warmup_level));
        let x = &u[warm_k..];
        prop_assert!(x.iter().all(|&v| v == d.low || v == d.high));
        // Levels change only on block boundaries, so every run is a whole number of holds.
        for k in 1..x.len() {
            if x[k] != x[k - 1] {
                prop_assert_eq!(k % hold_k, 0);
            }
        }
        prop_assert!(runs(x).iter().all(|r| r % hold_k == 0));
        prop_assert_eq!(d.samples().unwrap(), u);
    }
}
