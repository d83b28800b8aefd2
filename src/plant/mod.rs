//! Plants: anything that takes a zero-order-held input and produces a measured output.
//!
//! The soft finger (pseudo-rigid-body chain, docs/architecture.md §3) implements [`Plant`]; so do
//! the layers above it that wrap other dynamics as a plant (`sim` wraps a fitted difference
//! equation). This module imports nothing from the layers above it. Timing (docs/architecture.md §3): [`Plant::measure`] returns y(t_k)
//! at the current time, then [`Plant::advance`] holds u_k for one sample of `ts` seconds.
//!
//! Failure: [`Plant::advance`] is fallible ([`PlantError`]); an external plant process does its
//! round trip there and reports [`PlantError::External`]. [`Plant::measure`] is infallible (it
//! returns the state the last advance produced). Reset is not part of the trait: simulated
//! plants are rebuilt for each run, the process plant has its own `reset`.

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
    /// An external plant (a process, `crate::external`) failed: a late or malformed reply, a
    /// process that exited; the sentence names the plant and the sample.
    #[error("{0}")]
    External(String),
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
    /// Where the data comes from when it is not softpid's own simulation (an external plant:
    /// its name, command and whether a rerun reproduces it), recorded in datasets and sessions;
    /// `None` (the default) for the simulated plants.
    fn provenance(&self) -> Option<String> {
        None
    }
    /// The input range the plant clamps to (the finger's `actuation.u_min/u_max`, an
    /// external plant's declared range); `None` (the default) when it takes any input.
    fn input_range(&self) -> Option<(f64, f64)> {
        None
    }
}

/// A plant borrowed mutably is a plant (so a loop can run on a plant the caller keeps, e.g. an
/// external plant process reset between runs).
impl<P: Plant + ?Sized> Plant for &mut P {
    fn channel_names(&self) -> Vec<String> {
        (**self).channel_names()
    }
    fn measure(&mut self, channels: &mut Vec<f64>) -> f64 {
        (**self).measure(channels)
    }
    fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError> {
        (**self).advance(u, ts)
    }
    fn time(&self) -> f64 {
        (**self).time()
    }
    fn set_tip_force(&mut self, force: [f64; 2]) -> bool {
        (**self).set_tip_force(force)
    }
    fn provenance(&self) -> Option<String> {
        (**self).provenance()
    }
    fn input_range(&self) -> Option<(f64, f64)> {
        (**self).input_range()
    }
}

/// A plant whose next step fails once `cancelled` says so ([`PlantError::External`]
/// "cancelled by the user"): a job's cancel stops a loop or an experiment at the next sample.
pub struct Cancellable<'a, P: Plant + ?Sized> {
    /// The plant.
    pub plant: &'a mut P,
    /// Whether the job was cancelled.
    pub cancelled: &'a dyn Fn() -> bool,
}

impl<P: Plant + ?Sized> Plant for Cancellable<'_, P> {
    fn channel_names(&self) -> Vec<String> {
        self.plant.channel_names()
    }
    fn measure(&mut self, channels: &mut Vec<f64>) -> f64 {
        self.plant.measure(channels)
    }
    fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError> {
        if (self.cancelled)() {
            return Err(PlantError::External("cancelled by the user".to_string()));
        }
        self.plant.advance(u, ts)
    }
    fn time(&self) -> f64 {
        self.plant.time()
    }
    fn set_tip_force(&mut self, force: [f64; 2]) -> bool {
        self.plant.set_tip_force(force)
    }
    fn provenance(&self) -> Option<String> {
        self.plant.provenance()
    }
    fn input_range(&self) -> Option<(f64, f64)> {
        self.plant.input_range()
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
