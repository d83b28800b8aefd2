//! PRBS experiments and datasets.
//!
//! A [`Dataset`] is uniformly sampled `t, u, y` (plus optional extra channels such as joint
//! angles) in the MATLAB `iddata` timing convention (DESIGN.md §3): row k holds y(t_k),
//! measured at t_k, and u_k, the input held from t_k until t_{k+1} (zero-order hold). `ts` is
//! in seconds, `u` in actuation units, `y` = ΔR in cm.

mod dataset;

pub use dataset::{Channel, Dataset, DatasetError, DatasetMeta};
