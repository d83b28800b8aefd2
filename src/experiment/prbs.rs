//! PRBS excitation designs: a random binary sequence and a maximum-length LFSR sequence, each
//! after a constant warm-up, sampled onto the `ts` grid.
//!
//! A design produces one input value per sample (zero-order hold, docs/architecture.md §3): sample k
//! (t_k = k·ts, s) is applied on [t_k, t_{k+1}). The first `warmup/ts` samples sit at
//! `warmup_level` (logged, excluded from identification through [`Dataset::warmup`]); the next
//! `duration/ts` samples switch between `low` and `high`:
//!
//! * **Random binary** ([`PrbsKind::Random`]): the excitation is cut into blocks of `hold` s;
//!   each block is `high` or `low` with probability ½, independently (a fair coin from a
//!   `ChaCha8Rng` seeded with `seed`; the same seed gives the same sequence on every machine).
//!   The level may stay the same across blocks, so runs last whole multiples of `hold`. Its
//!   power spectrum is ∝ sinc²(π f·hold): first null at 1/hold Hz, −3 dB near 0.44/hold Hz.
//! * **Maximum-length sequence** ([`PrbsKind::Mls`]): a Fibonacci LFSR of register length n
//!   (2 ≤ n ≤ 31) with primitive feedback taps ([`lfsr_taps`]), started from the all-ones
//!   state and clocked every `hold` s; output bit 1 → `high`, 0 → `low`. Its period is
//!   2ⁿ − 1 clocks, with 2ⁿ⁻¹ ones and 2ⁿ⁻¹ − 1 zeros per period; the sequence repeats when
//!   `duration` exceeds a period. [`PrbsDesign::mls_period`] gives one period in s.
//!
//! If `duration` is not a whole number of `hold`s, the last block is cut short. `hold`,
//! `duration` and `warmup` must be whole multiples of `ts` (relative tolerance 1e-9).
//!
//! [`Dataset::warmup`]: super::Dataset::warmup

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of an invalid design; each names the field at fault.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DesignError {
    /// A level of the design lies outside the plant's input range.
    #[error(
        "`{field}` = {value} lies outside the plant's input range {lo}–{hi}: choose PRBS levels inside it"
    )]
    OutsideRange {
        /// The level (`low`, `high`, `warmup_level`).
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range's lower end.
        lo: f64,
        /// The range's upper end.
        hi: f64,
    },
    /// A value is NaN or infinite.
    #[error("`{field}` = {value} is not a finite number")]
    NotFinite {
        /// The field (`low`, `hold`, …).
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A duration that must be positive is zero or negative.
    #[error("`{field}` = {value} s must be positive")]
    NotPositive {
        /// The field (`ts`, `hold`, `duration`).
        field: &'static str,
        /// Its value in s.
        value: f64,
    },
    /// A duration that may be zero is negative.
    #[error("`{field}` = {value} s must not be negative")]
    Negative {
        /// The field (`warmup`).
        field: &'static str,
        /// Its value in s.
        value: f64,
    },
    /// A duration is not a whole number of samples.
    #[error("`{field}` = {value} s is not a whole multiple of the sample time ts = {ts} s")]
    NotMultipleOfTs {
        /// The field (`hold`, `duration`, `warmup`).
        field: &'static str,
        /// Its value in s.
        value: f64,
        /// The sample time in s.
        ts: f64,
    },
    /// `low` is not below `high`.
    #[error("`low` = {low} must be below `high` = {high}")]
    LevelsNotOrdered {
        /// Low level.
        low: f64,
        /// High level.
        high: f64,
    },
    /// The LFSR register length is outside the table.
    #[error("`register_length` = {0} must be between 2 and 31")]
    RegisterLength(u32),
    /// The design has more samples than softpid will hold in memory.
    #[error(
        "the design has {samples} samples; at most {max} are allowed (check `duration` and `ts`)"
    )]
    TooManySamples {
        /// Samples requested.
        samples: f64,
        /// The cap.
        max: usize,
    },
}

/// The largest design softpid samples (≈ 28 h at 10 ms; 800 MB of `f64`).
pub const MAX_SAMPLES: usize = 10_000_000;

/// Which binary sequence a design plays after its warm-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PrbsKind {
    /// Random binary sequence: each `hold`-long block is high or low by a seeded fair coin.
    Random {
        /// Seed of the `ChaCha8Rng`.
        seed: u64,
    },
    /// Maximum-length LFSR sequence, clocked every `hold` s.
    Mls {
        /// Register length n (2..=31); period 2ⁿ − 1 clocks.
        register_length: u32,
    },
}

/// A PRBS experiment design: warm-up at a constant level, then a binary sequence.
///
/// ```
/// use softpid::experiment::{PrbsDesign, PrbsKind};
///
/// // The thesis design: 2.5 s at 27.5, then 8 s of 25/30 with a new level every 0.1 s.
/// let d = PrbsDesign::default();
/// assert_eq!(d.kind, PrbsKind::Random { seed: 1 });
/// let u = d.samples().unwrap();
/// assert_eq!(u.len(), 1050);
/// assert_eq!(d.warmup_samples().unwrap(), 250);
/// assert!(u[..250].iter().all(|&v| v == 27.5));
/// assert!(u[250..].iter().all(|&v| v == 25.0 || v == 30.0));
/// assert_eq!(u, d.samples().unwrap(), "deterministic for a seed");
///
/// // A maximum-length sequence of one full period: 2⁶ − 1 = 63 clocks of 0.1 s.
/// let m = PrbsDesign::mls(6, 0.1, 25.0, 30.0);
/// assert!((m.duration - 6.3).abs() < 1e-12);
/// let u = m.samples().unwrap();
/// let high = u[m.warmup_samples().unwrap()..].iter().filter(|&&v| v == 30.0).count();
/// assert_eq!(high, 32 * 10, "2⁵ ones of 10 samples each");
///
/// // Invalid designs name the field at fault.
/// let bad = PrbsDesign { hold: 0.015, ..PrbsDesign::default() };
/// assert_eq!(
///     bad.validate().unwrap_err().to_string(),
///     "`hold` = 0.015 s is not a whole multiple of the sample time ts = 0.01 s"
/// );
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrbsDesign {
    /// The sequence kind and its parameter (seed or register length).
    pub kind: PrbsKind,
    /// Low level (input units).
    pub low: f64,
    /// High level (input units).
    pub high: f64,
    /// Block length of the random sequence / clock period of the MLS, in s.
    pub hold: f64,
    /// Length of the binary sequence after the warm-up, in s.
    pub duration: f64,
    /// Warm-up length in s (may be 0).
    pub warmup: f64,
    /// Constant input during the warm-up.
    pub warmup_level: f64,
    /// Sample time in s.
    pub ts: f64,
}

impl Default for PrbsDesign {
    /// The thesis design (docs/architecture.md §3): warm-up 2.5 s at 27.5, then a random binary sequence
    /// 25/30 with hold 0.1 s for 8 s, seed 1, logged every 0.01 s.
    fn default() -> Self {
        Self {
            kind: PrbsKind::Random { seed: 1 },
            low: 25.0,
            high: 30.0,
            hold: 0.1,
            duration: 8.0,
            warmup: 2.5,
            warmup_level: 27.5,
            ts: 0.01,
        }
    }
}

/// Primitive feedback taps of a Fibonacci LFSR of register length n (2 ≤ n ≤ 31), as the
/// exponents of its feedback polynomial x^n + Σ x^tap + 1 (Xilinx XAPP 052 table); `None`
/// outside the table. Every polynomial is checked primitive in the tests.
///
/// ```
/// assert_eq!(softpid::experiment::lfsr_taps(7), Some(&[7u32, 6][..]));
/// assert_eq!(softpid::experiment::lfsr_taps(32), None);
/// ```
pub fn lfsr_taps(n: u32) -> Option<&'static [u32]> {
    const TAPS: [&[u32]; 30] = [
        &[2, 1],
        &[3, 2],
        &[4, 3],
        &[5, 3],
        &[6, 5],
        &[7, 6],
        &[8, 6, 5, 4],
        &[9, 5],
        &[10, 7],
        &[11, 9],
        &[12, 6, 4, 1],
        &[13, 4, 3, 1],
        &[14, 5, 3, 1],
        &[15, 14],
        &[16, 15, 13, 4],
        &[17, 14],
        &[18, 11],
        &[19, 6, 2, 1],
        &[20, 17],
        &[21, 19],
        &[22, 21],
        &[23, 18],
        &[24, 23, 22, 17],
        &[25, 22],
        &[26, 6, 2, 1],
        &[27, 5, 2, 1],
        &[28, 25],
        &[29, 27],
        &[30, 6, 4, 1],
        &[31, 28],
    ];
    if (2..=31).contains(&n) {
        Some(TAPS[(n - 2) as usize])
    } else {
        None
    }
}

/// A Fibonacci linear-feedback shift register producing a maximum-length bit sequence.
///
/// ```
/// use softpid::experiment::Lfsr;
/// let bits: Vec<bool> = Lfsr::new(3).unwrap().take(14).collect();
/// // Period 2³ − 1 = 7, four ones and three zeros per period.
/// assert_eq!(bits[..7], bits[7..]);
/// assert_eq!(bits[..7].iter().filter(|&&b| b).count(), 4);
/// ```
#[derive(Debug, Clone)]
pub struct Lfsr {
    n: u32,
    state: u32,
    mask: u32,
}

impl Lfsr {
    /// A register of length n (2..=31) in the all-ones state.
    pub fn new(n: u32) -> Result<Self, DesignError> {
        let taps = lfsr_taps(n).ok_or(DesignError::RegisterLength(n))?;
        // Bit (n − tap) of the state is the tap's stage (stage n is the output, bit 0).
        let mask = taps.iter().fold(0u32, |m, &t| m | (1 << (n - t)));
        Ok(Self {
            n,
            state: (1u32 << n) - 1,
            mask,
        })
    }

    /// The period 2ⁿ − 1 in clocks.
    pub fn period(&self) -> u64 {
        (1u64 << self.n) - 1
    }
}

impl Iterator for Lfsr {
    type Item = bool;

    fn next(&mut self) -> Option<bool> {
        let out = self.state & 1 == 1;
        let fb = (self.state & self.mask).count_ones() & 1;
        self.state = (self.state >> 1) | (fb << (self.n - 1));
        Some(out)
    }
}

/// `x / ts` as a whole number of samples, or an error naming `field`.
fn whole_samples(field: &'static str, x: f64, ts: f64) -> Result<usize, DesignError> {
    let r = x / ts;
    let n = r.round();
    if (r - n).abs() > 1e-9 * n.max(1.0) {
        return Err(DesignError::NotMultipleOfTs {
            field,
            value: x,
            ts,
        });
    }
    if n > MAX_SAMPLES as f64 {
        return Err(DesignError::TooManySamples {
            samples: n,
            max: MAX_SAMPLES,
        });
    }
    Ok(n as usize)
}

impl PrbsDesign {
    /// Check the design's levels (low, high, the warm-up level) against an input `range`
    /// (`None`: any input): a level outside it is refused with the numbers.
    pub fn check_range(&self, range: Option<(f64, f64)>) -> Result<(), DesignError> {
        let Some((lo, hi)) = range else {
            return Ok(());
        };
        let levels = [
            ("low", self.low),
            ("high", self.high),
            ("warmup_level", self.warmup_level),
        ];
        for (field, value) in levels {
            if !(value >= lo && value <= hi) {
                return Err(DesignError::OutsideRange {
                    field,
                    value,
                    lo,
                    hi,
                });
            }
        }
        Ok(())
    }

    /// A random binary design with the thesis warm-up and sample time.
    pub fn random(seed: u64, hold: f64, duration: f64, low: f64, high: f64) -> Self {
        Self {
            kind: PrbsKind::Random { seed },
            low,
            high,
            hold,
            duration,
            ..Self::default()
        }
    }

    /// A maximum-length design of exactly one period ((2ⁿ − 1)·clock s) with the thesis
    /// warm-up and sample time.
    pub fn mls(register_length: u32, clock: f64, low: f64, high: f64) -> Self {
        let clocks = 1u64
            .checked_shl(register_length)
            .map_or(f64::INFINITY, |p| (p - 1) as f64);
        Self {
            kind: PrbsKind::Mls { register_length },
            low,
            high,
            hold: clock,
            duration: clocks * clock,
            ..Self::default()
        }
    }

    /// The seed of a random design.
    pub fn seed(&self) -> Option<u64> {
        match self.kind {
            PrbsKind::Random { seed } => Some(seed),
            PrbsKind::Mls { .. } => None,
        }
    }

    /// One period of an MLS design in s ((2ⁿ − 1)·hold); `None` for a random design.
    pub fn mls_period(&self) -> Option<f64> {
        match self.kind {
            PrbsKind::Mls { register_length } if register_length < 64 => {
                Some(((1u64 << register_length) - 1) as f64 * self.hold)
            }
            _ => None,
        }
    }

    /// Check every field (finite, positive durations, whole multiples of `ts`, `low < high`,
    /// register length in the table, at most [`MAX_SAMPLES`] samples).
    pub fn validate(&self) -> Result<(), DesignError> {
        if let PrbsKind::Mls { register_length } = self.kind {
            lfsr_taps(register_length).ok_or(DesignError::RegisterLength(register_length))?;
        }
        for (field, value) in [
            ("ts", self.ts),
            ("hold", self.hold),
            ("duration", self.duration),
            ("warmup", self.warmup),
            ("low", self.low),
            ("high", self.high),
            ("warmup_level", self.warmup_level),
        ] {
            if !value.is_finite() {
                return Err(DesignError::NotFinite { field, value });
            }
        }
        for (field, value) in [
            ("ts", self.ts),
            ("hold", self.hold),
            ("duration", self.duration),
        ] {
            if value <= 0.0 {
                return Err(DesignError::NotPositive { field, value });
            }
        }
        if self.warmup < 0.0 {
            return Err(DesignError::Negative {
                field: "warmup",
                value: self.warmup,
            });
        }
        if self.low >= self.high {
            return Err(DesignError::LevelsNotOrdered {
                low: self.low,
                high: self.high,
            });
        }
        let hold = whole_samples("hold", self.hold, self.ts)?;
        let dur = whole_samples("duration", self.duration, self.ts)?;
        let warm = whole_samples("warmup", self.warmup, self.ts)?;
        if hold == 0 {
            return Err(DesignError::NotMultipleOfTs {
                field: "hold",
                value: self.hold,
                ts: self.ts,
            });
        }
        if dur + warm > MAX_SAMPLES {
            return Err(DesignError::TooManySamples {
                samples: (dur + warm) as f64,
                max: MAX_SAMPLES,
            });
        }
        Ok(())
    }

    /// Warm-up length in samples.
    pub fn warmup_samples(&self) -> Result<usize, DesignError> {
        self.validate()?;
        whole_samples("warmup", self.warmup, self.ts)
    }

    /// Samples per hold / clock period.
    pub fn hold_samples(&self) -> Result<usize, DesignError> {
        self.validate()?;
        whole_samples("hold", self.hold, self.ts)
    }

    /// Total length in samples (warm-up + sequence).
    pub fn total_samples(&self) -> Result<usize, DesignError> {
        self.validate()?;
        Ok(whole_samples("warmup", self.warmup, self.ts)?
            + whole_samples("duration", self.duration, self.ts)?)
    }

    /// The binary levels of the excitation, one per hold block (true = high), enough to cover
    /// `duration` (the last block may be cut short).
    pub fn blocks(&self) -> Result<Vec<bool>, DesignError> {
        self.validate()?;
        let hold = whole_samples("hold", self.hold, self.ts)?;
        let dur = whole_samples("duration", self.duration, self.ts)?;
        let n_blocks = dur.div_ceil(hold);
        Ok(match self.kind {
            PrbsKind::Random { seed } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                (0..n_blocks).map(|_| rng.random::<bool>()).collect()
            }
            PrbsKind::Mls { register_length } => {
                Lfsr::new(register_length)?.take(n_blocks).collect()
            }
        })
    }

    /// The input sampled on the `ts` grid: warm-up samples, then the sequence (one value per
    /// sample, applied on [t_k, t_{k+1})).
    pub fn samples(&self) -> Result<Vec<f64>, DesignError> {
        let blocks = self.blocks()?;
        let hold = whole_samples("hold", self.hold, self.ts)?;
        let dur = whole_samples("duration", self.duration, self.ts)?;
        let warm = whole_samples("warmup", self.warmup, self.ts)?;
        let mut u = Vec::with_capacity(warm + dur);
        u.resize(warm, self.warmup_level);
        u.extend((0..dur).map(|k| {
            if blocks[k / hold] {
                self.high
            } else {
                self.low
            }
        }));
        Ok(u)
    }

    /// The excitation part of [`PrbsDesign::samples`] (after the warm-up).
    pub fn excitation(&self) -> Result<Vec<f64>, DesignError> {
        let mut u = self.samples()?;
        let warm = whole_samples("warmup", self.warmup, self.ts)?;
        u.drain(..warm);
        Ok(u)
    }

    /// A one-line description for dataset metadata and reports.
    pub fn describe(&self) -> String {
        let kind = match self.kind {
            PrbsKind::Random { seed } => {
                format!("random binary (seed {seed}), hold {} s", self.hold)
            }
            PrbsKind::Mls { register_length } => {
                format!(
                    "maximum-length LFSR (n = {register_length}), clock {} s",
                    self.hold
                )
            }
        };
        format!(
            "{kind}, levels {}/{}, {} s after a {} s warm-up at {}, ts = {} s",
            self.low, self.high, self.duration, self.warmup, self.warmup_level, self.ts
        )
    }
}
