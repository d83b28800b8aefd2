//! The [`Dataset`] type: uniformly sampled `t, u, y` plus extra channels and metadata.
//!
//! Timing (docs/architecture.md §3): `t[k] = t0 + k·ts`; `y[k]` measured at `t[k]`; `u[k]` applied on
//! `[t[k], t[k+1])`. The first `warmup` rows are logged but excluded from identification.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors building or reading a dataset. File errors name the file and line.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DatasetError {
    /// Columns of different lengths.
    #[error("column `{name}` has {len} rows but `t` has {expected}")]
    LengthMismatch {
        /// Column name.
        name: String,
        /// Its length.
        len: usize,
        /// The length of `t`.
        expected: usize,
    },
    /// Fewer than two samples.
    #[error("a dataset needs at least 2 samples, found {0}")]
    TooShort(usize),
    /// A value is NaN or infinite.
    #[error("column `{name}` row {row}: value is not a finite number")]
    NotFinite {
        /// Column name.
        name: String,
        /// Zero-based row.
        row: usize,
    },
    /// Time is not strictly increasing with a constant step.
    #[error("time is not uniformly sampled at row {row}: step {step} s, expected {ts} s")]
    NonUniform {
        /// Zero-based row.
        row: usize,
        /// The step found.
        step: f64,
        /// The step expected.
        ts: f64,
    },
    /// The sample time is not a positive finite number.
    #[error("sample time must be a positive number of seconds, found {0}")]
    BadSampleTime(f64),
    /// The warm-up covers the whole record.
    #[error("warm-up of {warmup} rows leaves no data in a record of {len} rows")]
    WarmupTooLong {
        /// Warm-up rows.
        warmup: usize,
        /// Total rows.
        len: usize,
    },
    /// A line of a file could not be parsed (`line` is 1-based, as an editor shows it).
    #[error("{file}:{line}: {msg}")]
    Parse {
        /// Path as given.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong on that line.
        msg: String,
    },
    /// A file could not be read or parsed.
    #[error("{file}: {msg}")]
    File {
        /// Path as given.
        file: String,
        /// What went wrong, with the line when known.
        msg: String,
    },
}

/// An extra logged signal (e.g. a joint angle in rad).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Channel {
    /// Column name (`q1` … for joint angles).
    pub name: String,
    /// One value per row.
    pub values: Vec<f64>,
}

/// Where a dataset came from; carried along for reports and sessions.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DatasetMeta {
    /// Human-readable source: a file path or "experiment".
    pub source: String,
    /// Finger definition name or path, when simulated.
    pub finger: Option<String>,
    /// Seed of the excitation and noise, when simulated.
    pub seed: Option<u64>,
    /// A one-line description of the excitation design, when known.
    pub design: Option<String>,
    /// The external plant that produced the data (its name and command; such a run is not
    /// reproducible bit for bit unless the plant says so), `None` for softpid's own finger.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<String>,
    /// The input range an external plant declared while recording (`None`: softpid's own
    /// finger, or unknown); a session takes the tighter of it and the finger's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_range: Option<(f64, f64)>,
    /// Set when the run stopped early: why, in one sentence (the rows kept are those recorded
    /// before the failure).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partial: Option<String>,
}

/// Uniformly sampled input/output data in the `iddata` timing convention.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dataset {
    /// Sample time in s.
    pub ts: f64,
    /// Sample instants in s.
    pub t: Vec<f64>,
    /// Input held on `[t_k, t_{k+1})`.
    pub u: Vec<f64>,
    /// Output ΔR in cm measured at `t_k`.
    pub y: Vec<f64>,
    /// Extra channels, same length as `t`.
    pub channels: Vec<Channel>,
    /// Number of leading rows (warm-up) excluded from identification.
    pub warmup: usize,
    /// Provenance.
    pub meta: DatasetMeta,
}

impl Dataset {
    /// Build a dataset from `u`, `y` at sample time `ts` starting at t = 0, checking lengths,
    /// finiteness and the sample time.
    ///
    /// ```
    /// use softpid::experiment::Dataset;
    /// let d = Dataset::new(0.01, vec![1.0, 1.0, 0.0], vec![0.0, 0.1, 0.2]).unwrap();
    /// assert_eq!(d.len(), 3);
    /// assert!((d.t[2] - 0.02).abs() < 1e-15);
    /// ```
    pub fn new(ts: f64, u: Vec<f64>, y: Vec<f64>) -> Result<Self, DatasetError> {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(DatasetError::BadSampleTime(ts));
        }
        let t = (0..u.len()).map(|k| k as f64 * ts).collect();
        let d = Self {
            ts,
            t,
            u,
            y,
            channels: Vec::new(),
            warmup: 0,
            meta: DatasetMeta::default(),
        };
        d.validate()?;
        Ok(d)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Check every invariant: equal lengths, ≥ 2 rows, finite values, uniform increasing time
    /// (relative tolerance 1e-6 of `ts`), warm-up shorter than the record.
    pub fn validate(&self) -> Result<(), DatasetError> {
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(DatasetError::BadSampleTime(self.ts));
        }
        let n = self.t.len();
        if n < 2 {
            return Err(DatasetError::TooShort(n));
        }
        let cols = [("u", &self.u), ("y", &self.y)];
        for (name, col) in cols
            .into_iter()
            .chain(self.channels.iter().map(|c| (c.name.as_str(), &c.values)))
        {
            if col.len() != n {
                return Err(DatasetError::LengthMismatch {
                    name: name.to_string(),
                    len: col.len(),
                    expected: n,
                });
            }
            if let Some(row) = col.iter().position(|v| !v.is_finite()) {
                return Err(DatasetError::NotFinite {
                    name: name.to_string(),
                    row,
                });
            }
        }
        if let Some(row) = self.t.iter().position(|v| !v.is_finite()) {
            return Err(DatasetError::NotFinite {
                name: "t".to_string(),
                row,
            });
        }
        for k in 1..n {
            let step = self.t[k] - self.t[k - 1];
            if (step - self.ts).abs() > 1e-6 * self.ts.max(1e-9) + 1e-9 * self.t[k].abs() {
                return Err(DatasetError::NonUniform {
                    row: k,
                    step,
                    ts: self.ts,
                });
            }
        }
        if self.warmup >= n {
            return Err(DatasetError::WarmupTooLong {
                warmup: self.warmup,
                len: n,
            });
        }
        Ok(())
    }

    /// The extra channel called `name`, if present.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        self.channels
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.values.as_slice())
    }
}
