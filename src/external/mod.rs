//! External plants: a plant process spoken to over the plant protocol (docs/architecture.md
//! §3.11), so the experiment, the closed loop and the candidate check can run on SoMo/PyBullet
//! or on a real finger instead of the built-in one.
//!
//! This module is outside the pure core (it starts processes and does I/O); the core sees
//! only the [`crate::plant::Plant`] trait. [`protocol`] holds the messages, [`process`] the
//! softpid side ([`ProcessPlant`]), [`serve`] the plant side for plants written in Rust (the
//! `softpid plant` subcommand serves an identified model with injectable faults).
//!
//! Units: ts in s, u in the plant's declared input unit (the finger's actuation units unless
//! the hello names one), y = ΔR in cm.

pub mod check;
pub mod process;
pub mod protocol;
pub mod serve;

pub use check::{ExternalRow, check_candidates, run_closed_loop};
pub use process::{ExternalError, ExternalOptions, PlantCommand, ProcessPlant};
pub use protocol::{Hello, HostMsg, InputSpec, OutputSpec, PROTOCOL_VERSION, PlantMsg};
pub use serve::{Fault, Served, serve};

pub use crate::plant::Cancellable;

/// Where a run's plant comes from: the built-in finger (simulated in process) or an external
/// plant process.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum PlantSource {
    /// The session's finger, simulated by softpid.
    #[default]
    Finger,
    /// `exec:CMD ARGS`: a plant process.
    Exec(PlantCommand),
}

impl PlantSource {
    /// `finger` or `exec:CMD ARGS`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t == "finger" {
            return Ok(Self::Finger);
        }
        if t.starts_with("exec:") {
            return PlantCommand::parse(t).map(Self::Exec);
        }
        Err(format!(
            "`{t}` is not a plant: write finger or exec:\"COMMAND ARGS\""
        ))
    }
}
