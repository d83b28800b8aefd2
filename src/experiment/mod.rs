//! PRBS experiments and datasets.
//!
//! A [`Dataset`] is uniformly sampled `t, u, y` (plus optional extra channels such as joint
//! angles) in the MATLAB `iddata` timing convention (docs/architecture.md §3): row k holds y(t_k),
//! measured at t_k, and u_k, the input held from t_k until t_{k+1} (zero-order hold). `ts` is
//! in seconds, `u` in actuation units, `y` = ΔR in cm.
//!
//! * [`prbs`] — excitation designs ([`PrbsDesign`]: random binary or maximum-length LFSR, after
//!   a warm-up), sampled on the `ts` grid.
//! * [`spectrum`] — excitation spectrum ([`welch`]) and [`InputStats`].
//! * [`checks`] — design warnings ([`check_design`]): hold vs plant time scale, persistence of
//!   excitation, actuator range.
//! * [`runner`] — plays a design ([`run_design`]) or a recorded input ([`replay`]) into a
//!   [`crate::plant::Plant`] and logs the [`Dataset`].
//! * [`csv_io`] — dataset CSV read/write ([`read_csv`], [`write_csv`], `--held-before`).
//! * [`mat`] — MAT-file level 5 export ([`write_mat`]) for MATLAB `load`.

pub mod checks;
pub mod csv_io;
mod dataset;
pub mod mat;
pub mod prbs;
pub mod runner;
pub mod spectrum;

pub use checks::{CheckParams, DesignWarning, check_design};
pub use csv_io::{
    ReadOptions, format_f64, parse_csv_str, read_csv, to_csv_string, write_atomic, write_csv,
};
pub use dataset::{Channel, Dataset, DatasetError, DatasetMeta};
pub use mat::{to_mat_bytes, write_mat};
pub use prbs::{DesignError, Lfsr, MAX_SAMPLES, PrbsDesign, PrbsKind, lfsr_taps};
pub use runner::{RunError, play, replay, run_design, run_design_with_progress};
pub use spectrum::{InputStats, Spectrum, SpectrumError, fft_in_place, input_stats, welch};
