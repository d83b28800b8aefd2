//! Plants: anything that takes a zero-order-held input and produces a measured output.
//!
//! The soft finger (pseudo-rigid-body chain, docs/architecture.md §3) implements [`Plant`]; so do
//! the layers above it that wrap other dynamics as a plant (`sim` wraps a fitted difference
//! equation). This module imports nothing from the layers above it. Timing (docs/architecture.md §3): [`Plant::measure`] returns y(t_k)
//! at the current time, then [`Plant::advance`] holds u_k for one sample of `ts` seconds.

/// Errors of a plant while simulating.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PlantError {
    /// The state left the finite range (a diverging simulation).
    #[error("the simulation diverged at t = {t} s")]
    Diverged {
        /// Simulated time in s.
        t: f64,
    },
    /// An input was NaN or infinite.
    #[error("input u = {0} is not a finite number")]
    BadInput(f64),
}

/// A sampled plant under zero-order hold.
pub trait Plant {
    /// Names of the extra channels returned by [`Plant::measure`] (e.g. `q1`…`qN` in rad).
    fn channel_names(&self) -> Vec<String>;
    /// Measure the output y(t_k) in cm (with measurement noise when configured) and write the
    /// extra channels into `channels` (cleared first).
    fn measure(&mut self, channels: &mut Vec<f64>) -> f64;
    /// Hold `u` for `ts` seconds and advance the state to t_{k+1}.
    fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError>;
    /// Current simulated time in s.
    fn time(&self) -> f64;
    /// Apply an external tip force from now on (simulation units, as
    /// `environment.tip_force`); false when the plant has no such input (the default).
    fn set_tip_force(&mut self, _force: [f64; 2]) -> bool {
        false
    }
}

pub mod chain;
mod finger;
pub mod friction;
mod integrate;

pub use finger::{
    Actuation, DEFAULT_MAP_RANGE, Environment, FingerDef, FingerError, Joints, LastLink, Links,
    Measurement, Orientation, PerJoint, SOMO_FINGER_TOML, Tip, TipInertia,
};
pub use integrate::{DIVERGED_ANGLE, DIVERGED_CLAMP_STEPS, Finger, OdeMethod, SimSettings};
