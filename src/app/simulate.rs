//! The Simulate step: the designed controller tracking the thesis ramp on the nonlinear
//! finger, live, against the baseline; and the robustness sweep.
//!
//! The live run is a job that owns a [`ClosedLoop`] and advances it by a fixed number of
//! samples per 40 ms frame — 4 at 1× (ts = 10 ms: real time), 40 at 10×, 2000 at max — so
//! the samples are the same whatever the speed or frame rate; it streams them back with the
//! finger's joint angles (for the moving drawing). Speed and pause go to the job through its
//! control word. The scenario is the thesis one (ramp from the rest ΔR at the operating
//! input u₀ of the session's simulation settings, 10 s hold, 0.25 cm step). The baseline
//! (docs/architecture.md §3) is the session's ARX model (default ARX(2,2)) fitted on the session's
//! dataset with the Ziegler–Nichols PI rule, type 1 — as `session::pipeline::simulate`
//! computes it, so the results written into the session are the ones it reproduces.

use std::sync::atomic::Ordering;
use std::time::Duration;

use super::fields::{Bounds, Choice, FieldDef, FieldId, Number};
use super::{App, AppError, JobKind, JobOutput, Level, Step};
use crate::control::Pid;
use crate::session::pipeline::{baseline_result_until, finger_setup};
use crate::session::{BaselineResult, RobustnessRow, SimulationResult};
use crate::sim::metrics::RunMetrics;
use crate::sim::sweep::{SweepRow, default_variations, sweep};
use crate::sim::{ClosedLoop, Evaluation, FingerSetup, RunOutcome, Sample, Scenario, run_metrics};

/// Live simulation speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Speed {
    /// Real time.
    #[default]
    X1,
    /// Ten times real time.
    X10,
    /// As fast as possible (2000 samples per frame).
    Max,
}

impl Speed {
    /// Every speed, in cycling order.
    pub const ALL: [Speed; 3] = [Speed::X1, Speed::X10, Speed::Max];

    /// Display name.
    pub fn name(self) -> &'static str {
        match self {
            Speed::X1 => "1×",
            Speed::X10 => "10×",
            Speed::Max => "max",
        }
    }

    fn code(self) -> u32 {
        match self {
            Speed::X1 => 0,
            Speed::X10 => 1,
            Speed::Max => 2,
        }
    }

    /// The next speed.
    pub fn next(self) -> Speed {
        match self {
            Speed::X1 => Speed::X10,
            Speed::X10 => Speed::Max,
            Speed::Max => Speed::X1,
        }
    }
}

impl FieldId {
    /// Live simulation speed.
    pub const SIM_SPEED: FieldId = FieldId::new("simulate.speed");
    /// Button: run / pause / resume the live simulation.
    pub const SIM_RUN: FieldId = FieldId::new("simulate.run");
    /// Button: restart the live simulation.
    pub const SIM_RESTART: FieldId = FieldId::new("simulate.restart");
    /// Baseline overlay.
    pub const SIM_BASELINE: FieldId = FieldId::new("simulate.baseline");
    /// Button: run the robustness sweep.
    pub const SIM_SWEEP: FieldId = FieldId::new("simulate.sweep");
    /// Operating input u₀ of the closed-loop runs (actuation units).
    pub const SIM_U0: FieldId = FieldId::new("simulate.u0");
}

/// The Simulate step's fields.
pub(super) static FIELDS: &[FieldDef] = &[
    FieldDef::choice(
        FieldId::SIM_SPEED,
        "speed",
        Choice::new(
            |_| Speed::ALL.iter().map(|s| s.name().to_string()).collect(),
            |a| {
                Speed::ALL
                    .iter()
                    .position(|s| *s == a.sim.speed)
                    .unwrap_or(0)
            },
            |a, i| {
                a.sim.speed = Speed::ALL[i % Speed::ALL.len()];
                a.sim_control();
                Ok(())
            },
        ),
    ),
    FieldDef::button(FieldId::SIM_RUN, "[ Run ▶ ]", |a| {
        if a.job(JobKind::Simulate).is_some() {
            a.sim.paused = !a.sim.paused;
            a.sim_control();
        } else {
            a.start_simulation();
        }
        Ok(())
    })
    .label_of(
        |a| match (a.job(JobKind::Simulate).is_some(), a.sim.paused) {
            (true, false) => "[ Pause ]",
            (true, true) => "[ Resume ]",
            (false, _) => "[ Run ▶ ]",
        },
    ),
    FieldDef::button(FieldId::SIM_RESTART, "[ Restart ]", |a| {
        a.sim.paused = false;
        a.start_simulation();
        Ok(())
    }),
    FieldDef::toggle(
        FieldId::SIM_BASELINE,
        "baseline overlay",
        |a| a.sim.baseline_on,
        |a, on| {
            a.sim.baseline_on = on;
            Ok(())
        },
    ),
    FieldDef::button(FieldId::SIM_SWEEP, "[ Robustness sweep ]", |a| {
        a.start_sweep();
        Ok(())
    }),
    // The finger starts at rest at u₀ and the ramp starts from its ΔR there; the plant
    // verification runs at the same point, so a new u₀ makes Verify stale too.
    FieldDef::number(
        FieldId::SIM_U0,
        "operating u₀",
        Number::new(
            |a| Some(a.session.simulation.settings.u0),
            |a, v| {
                if let Some((lo, hi)) = a.session.finger.definition.input_range()
                    && !(lo..=hi).contains(&v)
                {
                    return Err(AppError::rejected(format!(
                        "expected an input within the finger's range [{lo}, {hi}], found {v}"
                    )));
                }
                a.session.simulation.settings.u0 = v;
                a.invalidate_from(Step::Verify);
                Ok(())
            },
        )
        .bounds(Bounds::ANY)
        .linear(0.5, 5.0),
    ),
];

/// Control word bit: paused.
const PAUSED: u32 = 1 << 8;
/// Frame of the live job.
const FRAME: Duration = Duration::from_millis(40);

/// Samples per frame at each speed (ts in s).
fn per_frame(code: u32, ts: f64) -> usize {
    let real = (FRAME.as_secs_f64() / ts).round().max(1.0) as usize;
    match code & 0xff {
        0 => real,
        1 => 10 * real,
        _ => 2000,
    }
}

/// Samples per call of the live run's inner loop (a frame's samples come in such chunks).
const CHUNK: usize = 10;

/// Up to `n` samples of the live run in chunks of [`CHUNK`], stopping early once a frame's
/// time since `t0` has passed or the job is cancelled: on a stiff finger a sample costs
/// milliseconds, and Esc must not wait for the 2000 samples of a max-speed frame. Stopping
/// early only moves samples to the next frame; the run is the same.
/// The live run of a loop, the one loop of the Simulate job on any plant: at the chosen speed
/// (paused: nothing), a frame of samples at a time (cut short at the frame's time), each frame
/// sent with the joint angles `q_of` gives for the chain drawing; cancelled between chunks.
fn stream<P: crate::plant::Plant>(
    cl: &mut ClosedLoop<P>,
    ctx: &super::JobCtx,
    where_: &str,
    q_of: impl Fn(&ClosedLoop<P>) -> Vec<f64>,
) -> Result<(), AppError> {
    let ts = cl.pid().config().ts;
    let total = cl.progress().1;
    ctx.partial(JobOutput::Sim(SimOutput::Start(total)));
    while !cl.is_finished() {
        if ctx.cancelled() {
            return Err(AppError::Cancelled);
        }
        let t0 = std::time::Instant::now();
        let word = ctx.control.load(Ordering::Relaxed);
        if word & PAUSED == 0 {
            let n = per_frame(word, ts);
            let new = step_within_frame(cl, n, ctx, t0);
            let q = q_of(cl);
            let (done, total) = cl.progress();
            ctx.progress(
                done as f64 / total.max(1) as f64,
                format!("t = {:.2} s{where_}", done as f64 * ts),
            );
            if !ctx.partial(JobOutput::Sim(SimOutput::Samples(new, q))) {
                return Err(AppError::Cancelled);
            }
        }
        if word & 0xff != 2 || word & PAUSED != 0 {
            std::thread::sleep(FRAME.saturating_sub(t0.elapsed()));
        }
    }
    if ctx.cancelled() {
        return Err(AppError::Cancelled);
    }
    Ok(())
}

fn step_within_frame<P: crate::plant::Plant>(
    cl: &mut ClosedLoop<P>,
    n: usize,
    ctx: &super::JobCtx,
    t0: std::time::Instant,
) -> Vec<Sample> {
    let mut out = Vec::new();
    while out.len() < n && !cl.is_finished() && !ctx.cancelled() {
        out.extend_from_slice(cl.step_n(CHUNK.min(n - out.len())));
        if t0.elapsed() >= FRAME {
            break;
        }
    }
    out
}

/// State of the Simulate step.
#[derive(Debug, Clone, Default)]
pub struct SimView {
    /// Speed of the live run.
    pub speed: Speed,
    /// Paused.
    pub paused: bool,
    /// Show the baseline.
    pub baseline_on: bool,
    /// Samples so far.
    pub samples: Vec<Sample>,
    /// Total samples of the scenario.
    pub total: usize,
    /// (t, r), (t, y), (t, e), (t, u) of the samples so far.
    pub r: Vec<(f64, f64)>,
    /// Output ΔR.
    pub y: Vec<(f64, f64)>,
    /// Error.
    pub e: Vec<(f64, f64)>,
    /// Input.
    pub u: Vec<(f64, f64)>,
    /// Joint angles now (rad), for the drawing.
    pub q: Vec<f64>,
    /// Chain points now (cm).
    pub chain: Vec<(f64, f64)>,
    /// Metrics once the run ended.
    pub metrics: Option<RunMetrics>,
    /// How the run ended.
    pub status: Option<RunOutcome>,
    /// Why an external plant failed (with [`RunOutcome::Failed`]).
    pub failure: Option<String>,
    /// The baseline's run.
    pub baseline: Option<Evaluation>,
    /// Baseline (t, y).
    pub baseline_y: Vec<(f64, f64)>,
    /// Baseline (t, e).
    pub baseline_e: Vec<(f64, f64)>,
    /// Baseline (t, u).
    pub baseline_u: Vec<(f64, f64)>,
    /// Why the baseline is missing.
    pub baseline_error: Option<String>,
    /// Robustness sweep rows.
    pub sweep: Vec<SweepRow>,
}

/// Live-run outputs.
#[derive(Debug)]
pub enum SimOutput {
    /// The run starts: total samples.
    Start(usize),
    /// New samples and the joint angles after them.
    Samples(Vec<Sample>, Vec<f64>),
    /// The baseline run.
    Baseline(Box<BaselineResult>),
    /// Why the baseline run failed (shown instead of it).
    BaselineFailed(String),
    /// The run ended: its status and the step's result for the session.
    End(Box<SimulationResult>, RunOutcome),
    /// Sweep rows.
    Sweep(Vec<SweepRow>),
}

/// The live run on an external plant (docs/architecture.md §3.11): the plant is started and
/// reset to rest at u₀ in the job, the thesis scenario starts at its measured rest ΔR, samples
/// stream at the chosen speed (a real plant runs at its own pace whatever the speed), Esc
/// cancels at the next sample (the plant gets its safe input). No baseline (it is a finger
/// comparison); the static gain shown is the simulated finger's.
fn simulate_external(
    cmd: &str,
    setup: &FingerSetup,
    pid: Pid,
    ctx: &super::jobs::JobCtx,
) -> Result<JobOutput, AppError> {
    use super::external_run::{Cancellable, joint_angles, start};
    let ts = pid.config().ts;
    let mut plant = start(cmd, ts, setup.u0)?;
    let (rest, opts) = crate::external::check::start_at_rest(&mut plant, &pid, setup.u0)?;
    let provenance = plant.describe();
    let names = crate::plant::Plant::channel_names(&plant);
    let static_gain = setup.static_gain()?;
    // The steps laid on the twin, as the qualification lays them.
    let scenario = crate::sim::qualify::StepPlan::of(setup)?.thesis_scenario(rest);
    ctx.partial(JobOutput::Sim(SimOutput::BaselineFailed(
        "the baseline runs on the simulated finger, not on the external plant".to_string(),
    )));
    let cancelled = || ctx.cancelled();
    let guarded = Cancellable {
        plant: &mut plant,
        cancelled: &cancelled,
    };
    let mut cl = ClosedLoop::new(guarded, pid, scenario.samples(ts), opts)?;
    stream(&mut cl, ctx, " on the external plant", |cl| {
        joint_angles(&names, cl.channels())
    })?;
    let out = run_end(cl, rest, static_gain, scenario, None, Some(provenance));
    plant.close();
    Ok(out)
}

/// The job output of a finished live run: its trace scored on `scenario`, with the rest ΔR,
/// the static gain, the baseline and the plant's provenance (`None`: the simulated finger).
fn run_end<P: crate::plant::Plant>(
    cl: ClosedLoop<P>,
    rest: f64,
    static_gain: f64,
    scenario: Scenario,
    baseline: Option<crate::session::BaselineResult>,
    plant: Option<String>,
) -> JobOutput {
    let status = cl.status();
    let trace = cl.into_trace();
    let metrics = run_metrics(&trace, &scenario);
    JobOutput::Sim(SimOutput::End(
        Box::new(SimulationResult {
            rest_delta_r: rest,
            static_gain,
            scenario,
            controller: Evaluation { trace, metrics },
            baseline,
            robustness: Vec::new(),
            plant,
        }),
        status,
    ))
}

impl App {
    fn finger_setup(&self) -> FingerSetup {
        finger_setup(&self.session)
    }

    /// Start (or restart) the live simulation of the current controller.
    pub(crate) fn start_simulation(&mut self) {
        let pid = match Pid::new(self.tune.cfg.clone()) {
            Ok(p) => p,
            Err(e) => {
                self.say(Level::Error, format!("no controller to simulate: {e}"));
                return;
            }
        };
        if self.session.identification.model.is_none() {
            self.say(Level::Error, "no controller yet: tune one in step 5");
            return;
        }
        if !self.may_start(JobKind::Simulate) {
            return;
        }
        let setup = self.finger_setup();
        // A thesis ramp beyond the actuator's reach is refused before anything runs, with the
        // operating point that centres it (docs/architecture.md §3.12).
        let scenario = match crate::session::pipeline::simulation_scenario(&setup) {
            Ok(sc) => sc,
            Err(e) => {
                self.say(
                    Level::Error,
                    format!("{e}: set the operating input u₀ in step 7's settings"),
                );
                return;
            }
        };
        let snapshot = self.session.clone();
        let keep_speed = self.sim.speed;
        // The last complete run is kept until the new one ends (Esc brings it back).
        if self.sim.metrics.is_some() {
            self.sim_last = Some(Box::new(self.sim.clone()));
        }
        self.sim = SimView {
            speed: keep_speed,
            baseline_on: self.sim.baseline_on,
            sweep: std::mem::take(&mut self.sim.sweep),
            ..SimView::default()
        };
        if let Some(cmd) = self.session.finger.plant.clone() {
            self.spawn(JobKind::Simulate, keep_speed.code(), move |ctx| {
                simulate_external(&cmd, &setup, pid, ctx)
            });
            return;
        }
        self.spawn(JobKind::Simulate, keep_speed.code(), move |ctx| {
            let rest = setup.rest_delta_r()?;
            let static_gain = setup.static_gain()?;
            let ts = pid.config().ts;
            // The baseline first (a full run, ~50 ms), then the live run.
            let baseline = baseline_result_until(&snapshot, &setup, &scenario, &|| ctx.cancelled())
                .map_err(|e| e.to_string())
                .transpose();
            if ctx.cancelled() {
                return Err(AppError::Cancelled);
            }
            if let Some(b) = &baseline {
                ctx.partial(JobOutput::Sim(match b {
                    Ok(b) => SimOutput::Baseline(Box::new(b.clone())),
                    Err(e) => SimOutput::BaselineFailed(e.clone()),
                }));
            }
            let finger = setup.at_rest()?;
            let opts = setup.loop_options(&pid);
            let mut cl = ClosedLoop::new(finger, pid, scenario.samples(ts), opts)?;
            stream(&mut cl, ctx, "", |cl| cl.plant().q().to_vec())?;
            Ok(run_end(
                cl,
                rest,
                static_gain,
                scenario,
                baseline.and_then(Result::ok),
                None,
            ))
        });
    }

    /// Run the robustness sweep of the current controller.
    pub(crate) fn start_sweep(&mut self) {
        let pid = match Pid::new(self.tune.cfg.clone()) {
            Ok(p) => p,
            Err(e) => {
                self.say(Level::Error, format!("no controller to sweep: {e}"));
                return;
            }
        };
        if !self.may_start(JobKind::Sweep) {
            return;
        }
        let setup = self.finger_setup();
        self.spawn(JobKind::Sweep, 0, move |ctx| {
            let scenario = setup.thesis_scenario()?;
            let vars = default_variations(&setup);
            let rows = sweep(
                &setup,
                &pid,
                &scenario,
                &vars,
                &|done, total| {
                    ctx.progress(
                        done as f64 / total.max(1) as f64,
                        format!("{done}/{total} variations"),
                    );
                },
                // A cancelled sweep stops its runs at the next sample, not only the UI.
                &|| ctx.cancelled(),
            )?;
            Ok(JobOutput::Sim(SimOutput::Sweep(rows)))
        });
    }

    /// Index of the first sweep row in the Simulate list.
    pub fn sweep_rows_start(&self) -> usize {
        self.field_count(Step::Simulate)
    }

    /// The robustness-sweep row selected in the Simulate list (None: a field is selected).
    pub fn selected_sweep_row(&self) -> Option<usize> {
        self.selected[Step::Simulate.index()]
            .checked_sub(self.sweep_rows_start())
            .filter(|i| *i < self.sim.sweep.len())
    }

    /// Enter on sweep row `i`: the row in words on the status line.
    pub(crate) fn activate_sweep_row(&mut self, i: usize) {
        let Some(row) = self.sim.sweep.get(i) else {
            return;
        };
        let text = match &row.result {
            Ok(m) => {
                let c = super::text::sweep_cells(m);
                format!(
                    "{}: stable {}, RMSE* {} cm after the 1st flip, hold ptp {} cm, hunting {}, step {}",
                    row.variation.name, c[0], c[1], c[2], c[3], c[4]
                )
            }
            Err(e) => format!("{}: {e}", row.variation.name),
        };
        self.say(Level::Info, text);
    }

    /// The live view shows a finished run made before the controller, the finger or the
    /// operating point changed (the step lost its ✓): drawn, but marked stale.
    pub fn sim_stale(&self) -> bool {
        self.sim.metrics.is_some()
            && !self.done[Step::Simulate.index()]
            && self.job(JobKind::Simulate).is_none()
    }

    /// A restart was cancelled or failed: the last complete run comes back (speed and the
    /// overlay as they are now, the sweep kept).
    pub(crate) fn restore_last_run(&mut self) {
        if let Some(mut last) = self.sim_last.take() {
            last.speed = self.sim.speed;
            last.baseline_on = self.sim.baseline_on;
            last.sweep = std::mem::take(&mut self.sim.sweep);
            self.sim = *last;
        }
    }

    /// Write the control word (speed, pause) of the running simulation.
    pub(crate) fn sim_control(&mut self) {
        let word = self.sim.speed.code() | if self.sim.paused { PAUSED } else { 0 };
        if let Some(j) = self.job(JobKind::Simulate) {
            j.control.store(word, Ordering::Relaxed);
        }
    }

    pub(crate) fn sim_output(&mut self, out: SimOutput) {
        match out {
            SimOutput::Start(n) => self.sim.total = n,
            SimOutput::Samples(s, q) => {
                for x in &s {
                    self.sim.r.push((x.t, x.r));
                    self.sim.y.push((x.t, x.y));
                    self.sim.e.push((x.t, x.e));
                    self.sim.u.push((x.t, x.u));
                }
                self.sim.samples.extend(s);
                if let Ok(chain) = crate::plant::chain::Chain::new(&self.session.finger.definition)
                {
                    self.sim.chain = super::geometry::chain_points(&chain, &q);
                }
                self.sim.q = q;
            }
            SimOutput::Baseline(b) => {
                let ev = b.evaluation;
                self.sim.baseline_y = ev.trace.samples.iter().map(|x| (x.t, x.y)).collect();
                self.sim.baseline_e = ev.trace.samples.iter().map(|x| (x.t, x.e)).collect();
                self.sim.baseline_u = ev.trace.samples.iter().map(|x| (x.t, x.u)).collect();
                self.sim.baseline = Some(ev);
            }
            SimOutput::BaselineFailed(e) => self.sim.baseline_error = Some(e),
            SimOutput::End(mut r, status) => {
                self.sim_last = None;
                let stable = r.controller.metrics.stable;
                self.sim.metrics = Some(r.controller.metrics.clone());
                self.sim.status = Some(status);
                self.sim.failure = r.controller.trace.failure.clone();
                r.robustness = robustness_rows(&self.sim.sweep);
                // The session holds only finite numbers: a run whose metrics are not (an early
                // divergence) is shown but not stored.
                if crate::session::finite::check(&*r).is_ok() {
                    self.session.simulation.result = Some(*r);
                } else {
                    self.session.simulation.result = None;
                }
                self.complete(Step::Simulate);
                self.say(
                    if stable { Level::Info } else { Level::Warn },
                    match status {
                        RunOutcome::Diverged { t, .. } => {
                            format!("simulation diverged at t = {t:.2} s")
                        }
                        RunOutcome::Failed { t, .. } => format!(
                            "the external plant failed at t = {t:.2} s: {}",
                            self.sim.failure.as_deref().unwrap_or("no reason given")
                        ),
                        // The verdict in words, for screens too narrow for the metrics table.
                        _ => {
                            let m = self.sim.metrics.as_ref();
                            let clauses = m
                                .map(|m| m.failure_clauses("0.25 cm step"))
                                .unwrap_or_default();
                            format!(
                                "simulation finished: ramp RMSE* {} cm after the 1st flip; {}",
                                super::text::fmt_opt(m.map(|m| m.after_first_flip.rmse), 4),
                                if clauses.is_empty() {
                                    "holds still, survives the 0.25 cm step".to_string()
                                } else {
                                    clauses.join("; ")
                                }
                            )
                        }
                    },
                );
            }
            SimOutput::Sweep(rows) => {
                let n = rows.len();
                if let Some(r) = &mut self.session.simulation.result {
                    r.robustness = robustness_rows(&rows);
                    self.dirty = true;
                }
                self.sim.sweep = rows;
                self.say(
                    Level::Info,
                    format!("robustness sweep done: {n} variations"),
                );
            }
        }
    }
}

/// Sweep rows as the session stores them (non-finite metrics become an error).
fn robustness_rows(rows: &[SweepRow]) -> Vec<RobustnessRow> {
    rows.iter()
        .map(|row| {
            let (metrics, error) = match &row.result {
                Ok(m) if crate::session::finite::check(m).is_ok() => (Some(m.clone()), None),
                Ok(_) => (
                    None,
                    Some("the metrics are not finite numbers (the run diverged early)".to_string()),
                ),
                Err(e) => (None, Some(e.clone())),
            };
            RobustnessRow {
                name: row.variation.name.clone(),
                overrides: row.variation.overrides.clone(),
                metrics,
                error,
            }
        })
        .collect()
}

impl SimView {
    /// The view of a stored simulation result (after opening a session).
    pub fn of_result(r: &SimulationResult) -> Self {
        let s = &r.controller.trace.samples;
        let b = r.baseline.as_ref().map(|b| &b.evaluation);
        SimView {
            total: s.len(),
            r: s.iter().map(|x| (x.t, x.r)).collect(),
            y: s.iter().map(|x| (x.t, x.y)).collect(),
            e: s.iter().map(|x| (x.t, x.e)).collect(),
            u: s.iter().map(|x| (x.t, x.u)).collect(),
            samples: s.clone(),
            metrics: Some(r.controller.metrics.clone()),
            baseline_y: b
                .map(|e| e.trace.samples.iter().map(|x| (x.t, x.y)).collect())
                .unwrap_or_default(),
            baseline_e: b
                .map(|e| e.trace.samples.iter().map(|x| (x.t, x.e)).collect())
                .unwrap_or_default(),
            baseline_u: b
                .map(|e| e.trace.samples.iter().map(|x| (x.t, x.u)).collect())
                .unwrap_or_default(),
            baseline: b.cloned(),
            sweep: r
                .robustness
                .iter()
                .map(|row| SweepRow {
                    variation: crate::sim::Variation {
                        name: row.name.clone(),
                        overrides: row.overrides.clone(),
                    },
                    result: match (&row.metrics, &row.error) {
                        (Some(m), _) => Ok(m.clone()),
                        (None, e) => Err(e.clone().unwrap_or_default()),
                    },
                })
                .collect(),
            ..SimView::default()
        }
    }
}
