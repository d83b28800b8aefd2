//! The Tune step's plant preview ("plant truth while tuning"): beside the model's prediction,
//! the working controller on the nominal finger.
//!
//! The run is [`FingerSetup::plant_preview`] (the thesis ramp from the rest ΔR at the
//! session's operating input u₀, 0.1 cm/s flipping every 5 s for 30 s, then a 10 s hold, no
//! step check: 4001 samples at ts = 10 ms), on the setup the Verify and Simulate steps use
//! (`session::pipeline::finger_setup`: the session's finger, its integration settings, the
//! Simulate step's u₀). The screen shows its ramp RMSE after the first flip (cm) and the
//! hold's hunting verdict (dominant frequency in Hz, 2A in cm; docs/architecture.md §3.10).
//!
//! It is a job of its own slot ([`JobKind::PlantPreview`]), beside the user's jobs: it is not
//! listed with them, Esc does not cancel it, and it never cancels them. While the Tune step is
//! shown, every action that leaves the working controller (or the finger setup) different
//! from the preview's starts a new one (latest request wins): the running one is cancelled
//! and forgotten, and a result whose controller or setup is no longer the working one is
//! dropped.

use super::super::{App, AppError, JobKind, JobOutput, RunningJob};
use crate::control::{Pid, PidConfig};
use crate::session::pipeline::finger_setup;
use crate::sim::FingerSetup;
use crate::sim::metrics::RunMetrics;

/// The plant preview of one controller on one finger setup.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantPreview {
    /// The controller it ran (or runs) for.
    pub config: PidConfig,
    /// The finger setup it ran (or runs) on.
    pub setup: FingerSetup,
    /// The run's metrics, once it finished (ramp RMSE after the first flip in cm, the hold).
    pub metrics: Option<RunMetrics>,
    /// Why the run failed.
    pub error: Option<String>,
    /// The run is in progress.
    pub running: bool,
}

/// The result of a plant-preview job: what it ran and what it measured.
#[derive(Debug)]
pub struct PreviewOutput {
    /// The controller.
    pub config: PidConfig,
    /// The finger setup.
    pub setup: FingerSetup,
    /// The run's metrics.
    pub metrics: RunMetrics,
}

impl PlantPreview {
    /// True when this preview is of `config` on `setup`.
    pub fn is_of(&self, config: &PidConfig, setup: &FingerSetup) -> bool {
        self.config == *config && self.setup == *setup
    }
}

impl App {
    /// True when the plant preview (finished, failed or running) is of the working controller
    /// on the session's finger setup.
    pub fn plant_preview_current(&self) -> bool {
        self.plant_preview
            .as_ref()
            .is_some_and(|p| p.is_of(&self.tune.cfg, &finger_setup(&self.session)))
    }

    /// Start the plant preview of the working controller unless the current one is of it
    /// (nothing without a model to tune on). A running preview of another controller is
    /// cancelled and forgotten.
    pub(crate) fn refresh_plant_preview(&mut self) {
        if self.tune_view.is_none() || self.plant_preview_current() {
            return;
        }
        if let Some(j) = self.preview_job.take() {
            j.cancel();
        }
        let config = self.tune.cfg.clone();
        let setup = finger_setup(&self.session);
        let pid = match Pid::new(config.clone()) {
            Ok(p) => p,
            Err(e) => {
                self.plant_preview = Some(PlantPreview {
                    config,
                    setup,
                    metrics: None,
                    error: Some(e.to_string()),
                    running: false,
                });
                return;
            }
        };
        // Too long to run after every key (`super::super::plausibility`): say why instead.
        if let Some(w) = self.job_warning(JobKind::PlantPreview) {
            self.plant_preview = Some(PlantPreview {
                config,
                setup,
                metrics: None,
                error: Some(format!(
                    "not run by itself: {w}; Simulate runs it on request"
                )),
                running: false,
            });
            return;
        }
        let id = self.next_job;
        self.next_job += 1;
        let (job_config, job_setup) = (config.clone(), setup.clone());
        self.preview_job = Some(RunningJob::spawn_with_waker(
            id,
            JobKind::PlantPreview,
            0,
            self.waker.clone(),
            move |ctx| {
                // Superseded before it started: do not run at all.
                if ctx.cancelled() {
                    return Err(AppError::Cancelled);
                }
                let ev = job_setup.plant_preview(&pid)?;
                Ok(JobOutput::PlantPreview(Box::new(PreviewOutput {
                    config: job_config,
                    setup: job_setup,
                    metrics: ev.metrics,
                })))
            },
        ));
        self.plant_preview = Some(PlantPreview {
            config,
            setup,
            metrics: None,
            error: None,
            running: true,
        });
    }

    /// The preview job ended with `result`: kept when it is of the working controller and
    /// setup, dropped otherwise (the preview then shows as stale).
    pub(crate) fn plant_preview_done(&mut self, result: Result<PreviewOutput, String>) {
        let current = finger_setup(&self.session);
        let cfg = self.tune.cfg.clone();
        let Some(p) = &mut self.plant_preview else {
            return;
        };
        p.running = false;
        match result {
            Ok(out) if out.config == cfg && out.setup == current && p.is_of(&cfg, &current) => {
                p.metrics = Some(out.metrics);
                p.error = None;
            }
            Ok(_) => {}
            Err(e) => p.error = Some(e),
        }
    }
}
