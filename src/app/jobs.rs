//! Background jobs: long computations on worker threads, reporting progress over channels.
//!
//! A job is a closure run on its own thread with a [`JobCtx`]: it reports progress (a
//! fraction in [0, 1] and a label) and finally one [`JobOutput`] or an error message. The
//! [`crate::app::App`] keeps the receiving end and drains it on every
//! [`crate::app::Action::Tick`], so the front end never blocks on a job. Cancelling sets a
//! shared flag the job may poll ([`JobCtx::cancelled`]) and forgets the job at once; late
//! messages of a forgotten job are dropped with its channel. A front end that sleeps until
//! something happens (the desktop window) gives the app a [`Waker`]: every message a job
//! sends also calls it, so the front end redraws when a job reports progress.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::thread;

use std::path::PathBuf;

use super::{AppError, SimOutput};
use crate::experiment::Dataset;
use crate::ident::Model;
use crate::plant::{Plant, PlantError};

/// Outputs of background jobs.
#[derive(Debug)]
pub enum JobOutput {
    /// The experiment's dataset.
    Dataset(Box<Dataset>),
    /// Optimised gains with the trade-off curve (Ms bound, ramp RMSE or None).
    Optimised {
        /// Gains found.
        gains: crate::control::Gains,
        /// Model ramp RMSE of the result, cm.
        rmse: f64,
        /// Ms of the result.
        ms: f64,
        /// (Ms bound, best RMSE) points; None where infeasible.
        tradeoff: Vec<(f64, Option<f64>)>,
    },
    /// The order table, the recommended order and its exact refit.
    Table(
        Box<crate::ident::order_table::OrderTable>,
        usize,
        Box<Model>,
    ),
    /// The model of the chosen order.
    Model(usize, Box<Model>),
    /// Live simulation or sweep output.
    Sim(SimOutput),
    /// The plant verification's candidate table.
    Verification(Box<crate::sim::Verification>),
    /// The session's controller qualified on the external plant.
    PlantCheck(Box<crate::external::check::PlantCheck>),
    /// The Tune step's plant preview of one controller.
    PlantPreview(Box<super::tune::PreviewOutput>),
    /// Files were written (report, C source); and, when the session's file was up to date,
    /// that file re-saved with the export recorded, and the edit generation saved.
    Written(Vec<PathBuf>, Option<(PathBuf, u64)>),
    /// The session was saved to this file; the number is the edit generation saved.
    Saved(PathBuf, u64),
}

/// What a job is doing, for the status line and for the app to route its result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobKind {
    /// Running the PRBS experiment on the finger.
    Experiment,
    /// Estimating the order table.
    Identify,
    /// Optimising the PID gains.
    Optimise,
    /// The plant verification: every candidate controller on the finger.
    Verify,
    /// The live closed-loop simulation.
    Simulate,
    /// The robustness sweep.
    Sweep,
    /// Saving or exporting files.
    Export,
    /// The Tune step's plant preview (its own slot: see [`crate::app::tune`]'s preview).
    PlantPreview,
    /// The session's controller through the qualification's runs on the external plant.
    PlantQualify,
}

impl JobKind {
    /// Human name used in the status line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Experiment => "experiment",
            Self::Identify => "identification",
            Self::Optimise => "optimiser",
            Self::Verify => "verification",
            Self::Simulate => "simulation",
            Self::Sweep => "robustness sweep",
            Self::Export => "export",
            Self::PlantPreview => "plant preview",
            Self::PlantQualify => "qualification on the external plant",
        }
    }
}

/// A message from a job to the app.
#[derive(Debug)]
pub enum JobEvent {
    /// Progress: fraction done in [0, 1] and a short label.
    Progress(f64, String),
    /// Intermediate output (e.g. new samples of the live simulation); the job goes on.
    Partial(JobOutput),
    /// The job finished with this output.
    Done(JobOutput),
    /// The job failed with this message.
    Failed(String),
}

/// Called from a worker thread after each message it sends (no UI types: a front end puts
/// its own "redraw now" in the closure). The default does nothing.
#[derive(Clone, Default)]
pub struct Waker(Option<Arc<dyn Fn() + Send + Sync>>);

impl Waker {
    /// A waker calling `f`.
    pub fn new(f: impl Fn() + Send + Sync + 'static) -> Self {
        Self(Some(Arc::new(f)))
    }

    /// Call it (no-op for the default waker).
    pub fn wake(&self) {
        if let Some(f) = &self.0 {
            f();
        }
    }
}

impl std::fmt::Debug for Waker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Waker(set)"
        } else {
            "Waker(none)"
        })
    }
}

/// The worker's side of a job: progress reporting and the cancel flag.
#[derive(Debug, Clone)]
pub struct JobCtx {
    tx: Sender<JobEvent>,
    waker: Waker,
    cancel: Arc<AtomicBool>,
    /// Shared control word for jobs that take commands while running (the live simulation
    /// reads its speed and pause state from it).
    pub control: Arc<AtomicU32>,
}

impl JobCtx {
    /// Report progress `frac` ∈ [0, 1] with a label. Returns false when the app is gone.
    pub fn progress(&self, frac: f64, label: impl Into<String>) -> bool {
        let ok = self
            .tx
            .send(JobEvent::Progress(frac.clamp(0.0, 1.0), label.into()))
            .is_ok();
        self.waker.wake();
        ok
    }

    /// Send intermediate output. Returns false when the app is gone.
    pub fn partial(&self, out: JobOutput) -> bool {
        let ok = self.tx.send(JobEvent::Partial(out)).is_ok();
        self.waker.wake();
        ok
    }

    /// True once the app cancelled the job.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// The app's side of a running job.
#[derive(Debug)]
pub struct RunningJob {
    /// Unique id within the app.
    pub id: u64,
    /// What it does.
    pub kind: JobKind,
    /// Last reported fraction done.
    pub progress: f64,
    /// Last reported label.
    pub label: String,
    /// Shared control word (see [`JobCtx::control`]).
    pub control: Arc<AtomicU32>,
    rx: Receiver<JobEvent>,
    cancel: Arc<AtomicBool>,
}

impl RunningJob {
    /// Start `work` on a worker thread.
    pub fn spawn<F>(id: u64, kind: JobKind, control: u32, work: F) -> Self
    where
        F: FnOnce(&JobCtx) -> Result<JobOutput, AppError> + Send + 'static,
    {
        Self::spawn_with_waker(id, kind, control, Waker::default(), work)
    }

    /// As [`RunningJob::spawn`], calling `waker` after every message the job sends.
    pub fn spawn_with_waker<F>(id: u64, kind: JobKind, control: u32, waker: Waker, work: F) -> Self
    where
        F: FnOnce(&JobCtx) -> Result<JobOutput, AppError> + Send + 'static,
    {
        let (tx, rx) = mpsc::channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let control = Arc::new(AtomicU32::new(control));
        let ctx = JobCtx {
            tx: tx.clone(),
            waker: waker.clone(),
            cancel: cancel.clone(),
            control: control.clone(),
        };
        let spawned = thread::Builder::new()
            .name(format!("softpid-{}", kind.name()))
            .spawn(move || {
                // A panicking job must not take the UI down: report it as a failure.
                let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&ctx)));
                let ev = match res {
                    Ok(Ok(out)) => JobEvent::Done(out),
                    Ok(Err(e)) => JobEvent::Failed(e.to_string()),
                    Err(_) => JobEvent::Failed(format!("the {} job panicked", kind.name())),
                };
                let _ = tx.send(ev);
                waker.wake();
            });
        if let Err(e) = spawned {
            let (tx2, rx2) = mpsc::channel();
            let _ = tx2.send(JobEvent::Failed(format!(
                "cannot start a worker thread: {e}"
            )));
            return Self {
                id,
                kind,
                progress: 0.0,
                label: String::new(),
                control,
                rx: rx2,
                cancel,
            };
        }
        Self {
            id,
            kind,
            progress: 0.0,
            label: "starting".into(),
            control,
            rx,
            cancel,
        }
    }

    /// Ask the worker to stop.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Messages received so far, without blocking.
    pub fn drain(&self) -> Vec<JobEvent> {
        let mut v = Vec::new();
        while let Ok(ev) = self.rx.try_recv() {
            v.push(ev);
        }
        v
    }

    /// Wait for the next message up to `timeout`.
    pub fn recv_timeout(&self, timeout: std::time::Duration) -> Option<JobEvent> {
        match self.rx.recv_timeout(timeout) {
            Ok(ev) => Some(ev),
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(mpsc::RecvTimeoutError::Disconnected) => Some(JobEvent::Failed(format!(
                "the {} job stopped without a result",
                self.kind.name()
            ))),
        }
    }
}

/// A plant that stops working once its job is cancelled: from then on `advance` returns at
/// once, so a run on it (an experiment on a stiff finger, minutes of sub-steps) ends within
/// a sample and its worker thread does not keep a core busy for a result nobody reads. The
/// job checks [`JobCtx::cancelled`] after the run and reports [`AppError::Cancelled`].
pub(crate) struct StopWhenCancelled<'a, P> {
    /// The plant.
    pub plant: P,
    /// The job's context.
    pub ctx: &'a JobCtx,
}

impl<P: Plant> Plant for StopWhenCancelled<'_, P> {
    fn channel_names(&self) -> Vec<String> {
        self.plant.channel_names()
    }

    fn measure(&mut self, channels: &mut Vec<f64>) -> f64 {
        self.plant.measure(channels)
    }

    fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError> {
        if self.ctx.cancelled() {
            return Ok(());
        }
        self.plant.advance(u, ts)
    }

    fn time(&self) -> f64 {
        self.plant.time()
    }

    fn set_tip_force(&mut self, force: [f64; 2]) -> bool {
        self.plant.set_tip_force(force)
    }
}
