//! Closed-loop simulation: a [`Pid`](crate::control::Pid) on the nonlinear finger (or on an
//! identified model as plant), streamed sample by sample, scored, and checked for what only
//! the plant can show (hunting under dry friction, divergence after a step).
//!
//! * [`runner`] — the loop in the timing convention of docs/architecture.md §3 (u_k from r_k and y_k,
//!   held until t_{k+1}), bumpless start at the operating input, streaming, divergence bound.
//! * [`reference`] — step, thesis ramp (0.1 cm/s, flips every 5 s, 30 s, from the rest ΔR),
//!   sine, CSV table; the [`Scenario`] adds the hold and step checks.
//! * [`metrics`] — RMSE/IAE/ISE/max |e| (whole run and after the first flip), ramp error per
//!   segment, control effort, saturation time, hunting and step checks.
//! * [`ModelPlant`] — an identified model as a [`Plant`](crate::plant::Plant) about an
//!   operating point (here rather than in `plant`, so that `plant` imports nothing above it).
//! * [`evaluate`] — one controller on the finger or on a model, the finger's static gain.
//! * [`candidates`] — the controllers the pipeline designs (Ziegler–Nichols on the
//!   recommended model and its neighbours, optimised and robust designs, the ARX + ZN-PI
//!   baseline, with and without integrator dead-band), run on the finger, and the choice.
//!   [`candidates::verify`] is the plant verification every face calls.
//! * [`reach`] — the reachable ΔR band of an input range at the operating point, steps laid
//!   inside it, references refused with the input they need and the u₀ that centres them.
//! * [`calibrate`] — the finger's physical parameters fitted to measured data by
//!   simulation-error minimisation (grey-box calibration of the twin).
//! * [`sweep`] — one controller over finger variations, in parallel, in a fixed order.
//! * [`plausibility`] — before long work: does the step resolve the finger's modes, how long
//!   will it take (warnings in words).
//!
//! Units: t and ts in s, y and r = ΔR in cm, u in actuation units (SoMo's `action1`).

pub mod calibrate;
pub mod candidates;
pub mod evaluate;
pub mod metrics;
mod model_plant;
pub mod plant_tune;
pub mod plausibility;
pub mod qualify;
pub mod reach;
pub mod reference;
pub mod runner;
pub mod sweep;

pub use candidates::{
    Candidate, CandidateModels, CandidateResult, Verdict, Verification, recommend, verify,
};
pub use evaluate::{Evaluation, FingerSetup, PREVIEW_HOLD, preview_scenario, simulate_model};
pub use metrics::{
    HUNT_2A, HoldCheck, QUALIFY_2A, RunMetrics, StepCheck, WindowMetrics, run_metrics,
};
pub use model_plant::{ModelPlant, ModelPlantError};
pub use reference::{Reference, Scenario, Windows};
pub use runner::{
    ClosedLoop, DivergenceBound, DivergenceReason, LoopOptions, RunOutcome, Sample, Trace, run_loop,
};
pub use sweep::{SweepRow, Variation, sweep};

use thiserror::Error;

/// Errors of the closed-loop layer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A reference parameter is invalid.
    #[error("invalid reference: {0}")]
    BadReference(BadValue),
    /// A reference file is malformed.
    #[error("{file}, line {line}: {msg}")]
    Csv {
        /// The file.
        file: String,
        /// 1-based line (0: the file as a whole).
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// A loop or sweep parameter is invalid.
    #[error("{0}")]
    BadParameter(BadValue),
    /// The finger definition or a variation of it is invalid.
    #[error(transparent)]
    Finger(#[from] crate::plant::FingerError),
    /// A model cannot be used as a plant.
    #[error(transparent)]
    ModelPlant(#[from] ModelPlantError),
    /// A control-layer computation failed (tuning, analysis).
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// A design could not be made from a model (e.g. no ultimate point).
    #[error(transparent)]
    Design(#[from] CandidateError),
    /// The run was cancelled before it finished.
    #[error("cancelled")]
    Cancelled,
    /// The plant (a plant process) failed, could not start, or lacks an input the run needs.
    #[error("{0}")]
    Plant(String),
}

/// A named parameter and why its value is invalid (the payload of [`SimError::BadReference`]
/// and [`SimError::BadParameter`]); displays as the reason alone.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[error("{reason}")]
pub struct BadValue {
    /// The parameter, as the user names it (`ts`, `u0`, `hold`, `table`, …).
    pub name: &'static str,
    /// One sentence saying what is wrong, with the value found.
    pub reason: String,
}

impl BadValue {
    /// `name` is invalid because of `reason`.
    pub fn new(name: &'static str, reason: impl Into<String>) -> Self {
        Self {
            name,
            reason: reason.into(),
        }
    }
}

/// Why a candidate controller or the baseline model could not be made (the payload of
/// [`SimError::Design`]).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CandidateError {
    /// The control layer's design failed on the named model (e.g. no ultimate point).
    #[error("{model}: {source}")]
    Design {
        /// The model's name, e.g. `ARMAX(5)`.
        model: String,
        /// What failed.
        source: crate::control::design::DesignError,
    },
    /// The Ziegler–Nichols loop on the named model is unstable, so no Ms bound exists.
    #[error("{model}: the ZN loop is unstable (no Ms bound)")]
    NoMsBound {
        /// The model's name.
        model: String,
    },
    /// Fitting the baseline model failed.
    #[error("identification: {0}")]
    Identification(crate::ident::IdentError),
    /// The experiment for the baseline failed.
    #[error("the experiment failed: {0}")]
    Experiment(crate::experiment::RunError),
}
