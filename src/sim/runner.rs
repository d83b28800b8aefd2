//! The closed-loop runner: reference → [`Pid`] (with its limits and anti-windup) → plant under
//! zero-order hold → measurement → controller, one sample at a time, streamed.
//!
//! Timing (docs/architecture.md §3), for k = 0, 1, …: measure y_k = y(t_k) (with the plant's noise),
//! compute u_k = PID(r_k, y_k), log the sample (t_k, r_k, y_k, u_k, e_k = r_k − y_k), then hold
//! u_k for one sample (`advance(u_k, ts)`). The loop simulated is therefore exactly the loop
//! C(z)·G(z) that the control layer analyses (tests prove it on a model as plant).
//!
//! Start: the plant as given (e.g. the finger at rest at the operating input u₀ = 27.5) and a
//! bumpless controller ([`Pid::reset_bumpless_at`] with u₀, r₀ and the first error e₀), so u_0 = u₀
//! exactly and the first sample produces no kick.
//!
//! Streaming: [`ClosedLoop::step_n`] advances up to n samples and returns the new ones; a run
//! is the same stream collected, and the samples do not depend on how it was chunked. The
//! runner allocates nothing per sample (the sample buffer is reserved up front).
//!
//! Divergence ([`DivergenceBound`]): the run stops, with the time and the reason, as soon as
//! |e_k| exceeds `max_abs_error` (cm, default 5 cm: half the finger's length), |u_k − u₀|
//! exceeds `max_abs_input` (default 1000 input units, 40× the PRBS range), y_k or u_k is not
//! finite, or the plant reports [`PlantError::Diverged`] (the finger: a joint past a full
//! turn). Samples are logged only while finite, so a trace never holds NaN.

use serde::{Deserialize, Serialize};

use super::{BadValue, SimError};
use crate::control::Pid;
use crate::plant::{Plant, PlantError};

/// One logged sample of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// t_k in s.
    pub t: f64,
    /// Reference r_k (cm).
    pub r: f64,
    /// Measured output y_k (cm).
    pub y: f64,
    /// Input u_k, held during [t_k, t_{k+1}).
    pub u: f64,
    /// Error e_k = r_k − y_k (cm).
    pub e: f64,
    /// u_k at (or beyond) one of the saturation limits.
    pub saturated: bool,
}

/// Where a run stops as diverged (see the module header).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DivergenceBound {
    /// Largest |e| in cm.
    pub max_abs_error: f64,
    /// Largest |u − u₀| in input units.
    pub max_abs_input: f64,
}

impl Default for DivergenceBound {
    fn default() -> Self {
        Self {
            max_abs_error: 5.0,
            max_abs_input: 1000.0,
        }
    }
}

/// Why a run diverged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergenceReason {
    /// |e| beyond the bound.
    Error,
    /// |u − u₀| beyond the bound.
    Input,
    /// y or u not finite.
    NotFinite,
    /// The plant reported divergence (finger folded).
    Plant,
}

/// State of a run: running, finished, or stopped by a divergence bound (serialized with the
/// tag `state`; the loop's outcome, not the app's status line).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum RunOutcome {
    /// More samples to go.
    Running,
    /// Every reference sample ran.
    Finished,
    /// Stopped at sample `k`, time `t` = k·ts (s), for `reason`.
    Diverged {
        /// Sample at which the bound was hit: the last one logged for an error or input
        /// bound; for a plant divergence or a non-finite value, the first sample that could
        /// not be produced.
        k: usize,
        /// Time in s.
        t: f64,
        /// Why.
        reason: DivergenceReason,
    },
    /// An external plant failed (late or malformed reply, process gone: see
    /// [`Trace::failure`]); the samples before sample `k` are kept.
    Failed {
        /// The sample that could not be produced.
        k: usize,
        /// Its time in s.
        t: f64,
    },
}

/// Options of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopOptions {
    /// Sample time in s.
    pub ts: f64,
    /// Operating input u₀ (bumpless start).
    pub u0: f64,
    /// Divergence bound.
    pub bound: DivergenceBound,
    /// Input limits used to flag saturated samples (the PID's limits, or the actuator's range);
    /// `None`: never saturated.
    pub saturation: Option<(f64, f64)>,
    /// A tip-force step: from sample k on, the external tip force is this value (simulation
    /// units, as `environment.tip_force`); `None`: no disturbance.
    #[serde(default)]
    pub tip_force: Option<(usize, [f64; 2])>,
}

impl LoopOptions {
    /// `ts`, `u0`, the default bound, saturation flagged at the PID's limits if it has any.
    pub fn new(ts: f64, u0: f64, pid: &Pid) -> Self {
        Self {
            ts,
            u0,
            bound: DivergenceBound::default(),
            saturation: pid.config().limits,
            tip_force: None,
        }
    }
}

/// A finished (or diverged) run: the samples and how it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// Sample time in s.
    pub ts: f64,
    /// Every sample produced.
    pub samples: Vec<Sample>,
    /// Finished or diverged.
    pub status: RunOutcome,
    /// Number of reference samples (the length a finished run has).
    pub planned: usize,
    /// Why an external plant failed ([`RunOutcome::Failed`]), in one sentence.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

impl Trace {
    /// True when the run diverged.
    pub fn diverged(&self) -> bool {
        matches!(self.status, RunOutcome::Diverged { .. })
    }

    /// Time of divergence in s, if it diverged.
    pub fn divergence_time(&self) -> Option<f64> {
        match self.status {
            RunOutcome::Diverged { t, .. } => Some(t),
            _ => None,
        }
    }

    /// The outputs y_k.
    pub fn y(&self) -> Vec<f64> {
        self.samples.iter().map(|s| s.y).collect()
    }

    /// The inputs u_k.
    pub fn u(&self) -> Vec<f64> {
        self.samples.iter().map(|s| s.u).collect()
    }
}

/// A closed loop in progress (see the module header).
///
/// ```
/// use softpid::control::{Pid, PidConfig};
/// use softpid::ident::{Model, Structure};
/// use softpid::sim::ModelPlant;
/// use softpid::sim::{ClosedLoop, LoopOptions};
///
/// let m = Model::from_polynomials(Structure::Arx, 0.01, 1, vec![1.0, -0.9], vec![0.1], vec![1.0]).unwrap();
/// let plant = ModelPlant::new(&m, 27.5, 1.2).unwrap();
/// let pid = Pid::new(PidConfig::new(0.5, 5.0, 0.0, 0.01)).unwrap();
/// let opts = LoopOptions::new(0.01, 27.5, &pid);
/// let mut cl = ClosedLoop::new(plant, pid, vec![1.3; 500], opts).unwrap();
/// // A front end draws each chunk as it arrives.
/// while !cl.is_finished() {
///     let chunk = cl.step_n(100);
///     assert!(chunk.len() <= 100);
/// }
/// let trace = cl.into_trace();
/// assert_eq!(trace.samples[0].u, 27.5); // bumpless: no kick at the start
/// assert!((trace.samples[499].y - 1.3).abs() < 1e-3);
/// ```
#[derive(Debug, Clone)]
pub struct ClosedLoop<P: Plant> {
    plant: P,
    pid: Pid,
    reference: Vec<f64>,
    opts: LoopOptions,
    samples: Vec<Sample>,
    channels: Vec<f64>,
    status: RunOutcome,
    failure: Option<String>,
}

impl<P: Plant> ClosedLoop<P> {
    /// A loop that will run `reference` (one value per sample) on `plant` with `pid`; the
    /// controller is initialised bumplessly at the first sample.
    pub fn new(
        plant: P,
        pid: Pid,
        reference: Vec<f64>,
        opts: LoopOptions,
    ) -> Result<Self, SimError> {
        if !(opts.ts.is_finite() && opts.ts > 0.0) {
            return Err(SimError::BadParameter(BadValue::new(
                "ts",
                format!("the sample time must be positive, found {} s", opts.ts),
            )));
        }
        if (pid.config().ts - opts.ts).abs() > 1e-9 * opts.ts {
            return Err(SimError::BadParameter(BadValue::new(
                "pid.ts",
                format!(
                    "the controller's sample time {} s differs from the loop's {} s",
                    pid.config().ts,
                    opts.ts
                ),
            )));
        }
        if !opts.u0.is_finite() {
            return Err(SimError::BadParameter(BadValue::new(
                "u0",
                format!(
                    "the operating input u0 = {} is not a finite number",
                    opts.u0
                ),
            )));
        }
        if let Some(i) = reference.iter().position(|r| !r.is_finite()) {
            return Err(SimError::BadReference(BadValue::new(
                "reference",
                format!("reference sample {i} is not a finite number"),
            )));
        }
        let b = opts.bound;
        if !(b.max_abs_error > 0.0 && b.max_abs_input > 0.0) {
            return Err(SimError::BadParameter(BadValue::new(
                "bound",
                "the divergence bounds must be positive",
            )));
        }
        let names = plant.channel_names().len();
        Ok(Self {
            samples: Vec::with_capacity(reference.len()),
            channels: Vec::with_capacity(names),
            status: if reference.is_empty() {
                RunOutcome::Finished
            } else {
                RunOutcome::Running
            },
            plant,
            pid,
            reference,
            opts,
            failure: None,
        })
    }

    /// Advance by up to `n` samples; returns the samples produced by this call (empty once
    /// finished).
    pub fn step_n(&mut self, n: usize) -> &[Sample] {
        let start = self.samples.len();
        for _ in 0..n {
            if self.status != RunOutcome::Running {
                break;
            }
            self.step_one();
        }
        &self.samples[start..]
    }

    fn step_one(&mut self) {
        let k = self.samples.len();
        let ts = self.opts.ts;
        let t = k as f64 * ts;
        let r = self.reference[k];
        if let Some((at, force)) = self.opts.tip_force
            && at == k
            && !self.plant.set_tip_force(force)
        {
            self.status = RunOutcome::Diverged {
                k,
                t,
                reason: DivergenceReason::NotFinite,
            };
            return;
        }
        let y = self.plant.measure(&mut self.channels);
        let diverge = |reason| RunOutcome::Diverged { k, t, reason };
        if !y.is_finite() {
            self.status = diverge(DivergenceReason::NotFinite);
            return;
        }
        let e = r - y;
        if k == 0 {
            self.pid.reset_bumpless_at(self.opts.u0, r, e);
        }
        let u = self.pid.step(r, y);
        if !u.is_finite() {
            self.status = diverge(DivergenceReason::NotFinite);
            return;
        }
        let saturated = match self.opts.saturation {
            Some((lo, hi)) => u <= lo || u >= hi,
            None => false,
        };
        self.samples.push(Sample {
            t,
            r,
            y,
            u,
            e,
            saturated,
        });
        if e.abs() > self.opts.bound.max_abs_error {
            self.status = diverge(DivergenceReason::Error);
            return;
        }
        if (u - self.opts.u0).abs() > self.opts.bound.max_abs_input {
            self.status = diverge(DivergenceReason::Input);
            return;
        }
        match self.plant.advance(u, ts) {
            Ok(()) => {}
            Err(PlantError::Diverged { .. }) => {
                self.status = RunOutcome::Diverged {
                    k: k + 1,
                    t: (k + 1) as f64 * ts,
                    reason: DivergenceReason::Plant,
                };
                return;
            }
            Err(PlantError::BadInput(_)) => {
                self.status = diverge(DivergenceReason::NotFinite);
                return;
            }
            Err(PlantError::External(why)) => {
                self.status = RunOutcome::Failed {
                    k: k + 1,
                    t: (k + 1) as f64 * ts,
                };
                self.failure = Some(why);
                return;
            }
        }
        if k + 1 == self.reference.len() {
            self.status = RunOutcome::Finished;
        }
    }

    /// Run every remaining sample.
    pub fn run_to_end(&mut self) -> &[Sample] {
        self.step_n(usize::MAX)
    }

    /// True once finished or diverged.
    pub fn is_finished(&self) -> bool {
        self.status != RunOutcome::Running
    }

    /// Running, finished or diverged.
    pub fn status(&self) -> RunOutcome {
        self.status
    }

    /// Why an external plant failed, once [`RunOutcome::Failed`].
    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    /// Every sample so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// (samples done, samples planned).
    pub fn progress(&self) -> (usize, usize) {
        (self.samples.len(), self.reference.len())
    }

    /// The extra channels of the last measurement (the plant's `channel_names`).
    pub fn channels(&self) -> &[f64] {
        &self.channels
    }

    /// The plant (e.g. to draw the finger's shape).
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The controller in its current state.
    pub fn pid(&self) -> &Pid {
        &self.pid
    }

    /// Stop here and return the trace (status as it is: `Running` if stopped early).
    pub fn into_trace(self) -> Trace {
        Trace {
            ts: self.opts.ts,
            planned: self.reference.len(),
            samples: self.samples,
            status: self.status,
            failure: self.failure,
        }
    }
}

/// Run `reference` on `plant` with `pid` to the end (or divergence).
pub fn run_loop<P: Plant>(
    plant: P,
    pid: Pid,
    reference: Vec<f64>,
    opts: LoopOptions,
) -> Result<Trace, SimError> {
    let mut cl = ClosedLoop::new(plant, pid, reference, opts)?;
    cl.run_to_end();
    Ok(cl.into_trace())
}
