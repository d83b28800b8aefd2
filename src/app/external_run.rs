//! Jobs on an external plant (the Finger step's `plant` field, docs/architecture.md §3.11): the
//! plant process is started inside the job, off the UI thread, and every sample is a bounded
//! round trip, so the job streams and cancels like one on the simulated finger.
//!
//! [`Cancellable`] (`crate::external::Cancellable`) turns a cancel into a plant failure at the next sample: the experiment
//! keeps the rows recorded so far (a dataset marked partial), the loop ends `Failed`, and the
//! plant process is closed with its safe input when the job drops it.

use std::time::Duration;

use super::AppError;
use crate::external::{ExternalOptions, PlantCommand, ProcessPlant};

/// Longest wait for each reply of an external plant in the app's jobs.
pub const STEP_TIMEOUT: Duration = Duration::from_secs(5);

/// Start the plant `cmd` for a run at sample time `ts`; `safe` is the safe input when the
/// plant declares none (the run's operating input). Its stderr is kept, not echoed (the
/// terminal belongs to the TUI).
pub fn start(cmd: &str, ts: f64, safe: f64) -> Result<ProcessPlant, AppError> {
    let cmd = PlantCommand::parse(cmd).map_err(AppError::rejected)?;
    let opts = ExternalOptions {
        step_timeout: STEP_TIMEOUT,
        echo_stderr: false,
        ..ExternalOptions::default()
    };
    Ok(ProcessPlant::start_for(&cmd, &opts, ts, safe)?)
}

pub use crate::external::Cancellable;

/// The joint angles among a plant's channels (`q1` … `qN`), for drawing the chain.
pub fn joint_angles(names: &[String], values: &[f64]) -> Vec<f64> {
    names
        .iter()
        .zip(values)
        .filter(|(n, _)| {
            n.strip_prefix('q')
                .is_some_and(|d| d.parse::<usize>().is_ok())
        })
        .map(|(_, v)| *v)
        .collect()
}
