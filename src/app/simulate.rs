//! The Simulate step: the designed controller tracking the thesis ramp on the nonlinear
//! finger, live, against the baseline; and the robustness sweep.
//!
//! The live run is a job that owns a [`ClosedLoop`] and advances it by a fixed number of
//! samples per 40 ms frame — 4 at 1× (ts = 10 ms: real time), 40 at 10×, 2000 at max — so
//! the samples are the same whatever the speed or frame rate; it streams them back with the
//! finger's joint angles (for the moving drawing). Speed and pause go to the job through its
//! control word. The scenario is the thesis one (ramp from the rest ΔR at the operating
//! input = the PRBS warm-up level, 10 s hold, 0.25 cm step). The baseline (DESIGN.md §3) is
//! ARX(2,2) fitted on the session's dataset with the Ziegler–Nichols PI rule, type 1.

use std::sync::atomic::Ordering;
use std::time::Duration;

use super::{App, JobKind, JobOutput, Level, Step};
use crate::control::Pid;
use crate::ident::{ArxSpec, FitOptions};
use crate::sim::metrics::RunMetrics;
use crate::sim::sweep::{SweepRow, default_variations, sweep};
use crate::sim::{ClosedLoop, Evaluation, FingerSetup, Sample, Status, run_metrics};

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
    pub status: Option<Status>,
    /// The baseline's run.
    pub baseline: Option<Evaluation>,
    /// Baseline (t, y).
    pub baseline_y: Vec<(f64, f64)>,
    /// Baseline (t, e).
    pub baseline_e: Vec<(f64, f64)>,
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
    /// The baseline run (or why it failed).
    Baseline(Result<Box<Evaluation>, String>),
    /// The run ended.
    End(Box<RunMetrics>, Status),
    /// Sweep rows.
    Sweep(Vec<SweepRow>),
}

impl App {
    fn finger_setup(&self) -> FingerSetup {
        FingerSetup {
            def: self.session.finger.definition.clone(),
            settings: self.session.finger.sim.clone(),
            u0: self.session.experiment.design.warmup_level,
        }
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
        let setup = self.finger_setup();
        let data = self.session.experiment.dataset.clone();
        let nk = self
            .session
            .identification
            .model
            .as_ref()
            .map_or(1, |m| m.nk.max(1));
        let detrend = self.session.identification.settings.detrend;
        let keep_speed = self.sim.speed;
        self.sim = SimView {
            speed: keep_speed,
            baseline_on: self.sim.baseline_on,
            sweep: std::mem::take(&mut self.sim.sweep),
            ..SimView::default()
        };
        self.spawn(JobKind::Simulate, keep_speed.code(), move |ctx| {
            let scenario = setup.thesis_scenario().map_err(|e| e.to_string())?;
            let ts = pid.config().ts;
            // The baseline first: ARX(2,2) on the same experiment, ZN PI (type 1).
            if let Some(d) = &data {
                let res = (|| -> Result<Box<Evaluation>, String> {
                    let arx = ArxSpec { na: 2, nb: 2, nk }
                        .fit_with(
                            d,
                            &FitOptions {
                                detrend,
                                ..FitOptions::default()
                            },
                        )
                        .map_err(|e| e.to_string())?;
                    let cfg = crate::sim::candidates::baseline_config(&arx, "baseline")
                        .map_err(|e| e.to_string())?;
                    let bpid = Pid::new(cfg).map_err(|e| e.to_string())?;
                    setup
                        .simulate(&bpid, &scenario)
                        .map(Box::new)
                        .map_err(|e| e.to_string())
                })();
                ctx.partial(JobOutput::Sim(SimOutput::Baseline(res)));
            }
            let finger = setup.at_rest().map_err(|e| e.to_string())?;
            let opts = setup.loop_options(&pid);
            let mut cl = ClosedLoop::new(finger, pid, scenario.samples(ts), opts)
                .map_err(|e| e.to_string())?;
            let total = cl.progress().1;
            ctx.partial(JobOutput::Sim(SimOutput::Start(total)));
            while !cl.is_finished() {
                if ctx.cancelled() {
                    return Err("stopped".into());
                }
                let t0 = std::time::Instant::now();
                let word = ctx.control.load(Ordering::Relaxed);
                if word & PAUSED == 0 {
                    let n = per_frame(word, ts);
                    let new = cl.step_n(n).to_vec();
                    let q = cl.plant().q().to_vec();
                    let (done, total) = cl.progress();
                    ctx.progress(
                        done as f64 / total.max(1) as f64,
                        format!("t = {:.2} s", done as f64 * ts),
                    );
                    if !ctx.partial(JobOutput::Sim(SimOutput::Samples(new, q))) {
                        return Err("the app is gone".into());
                    }
                }
                if word & 0xff != 2 || word & PAUSED != 0 {
                    std::thread::sleep(FRAME.saturating_sub(t0.elapsed()));
                }
            }
            let status = cl.status();
            let trace = cl.into_trace();
            let m = run_metrics(&trace, &scenario);
            Ok(JobOutput::Sim(SimOutput::End(Box::new(m), status)))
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
        let setup = self.finger_setup();
        self.spawn(JobKind::Sweep, 0, move |ctx| {
            let scenario = setup.thesis_scenario().map_err(|e| e.to_string())?;
            let vars = default_variations(&setup);
            let rows = sweep(&setup, &pid, &scenario, &vars, &|done, total| {
                ctx.progress(
                    done as f64 / total.max(1) as f64,
                    format!("{done}/{total} variations"),
                );
            })
            .map_err(|e| e.to_string())?;
            Ok(JobOutput::Sim(SimOutput::Sweep(rows)))
        });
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
            SimOutput::Baseline(Ok(ev)) => {
                self.sim.baseline_y = ev.trace.samples.iter().map(|x| (x.t, x.y)).collect();
                self.sim.baseline_e = ev.trace.samples.iter().map(|x| (x.t, x.e)).collect();
                self.sim.baseline = Some(*ev);
            }
            SimOutput::Baseline(Err(e)) => self.sim.baseline_error = Some(e),
            SimOutput::End(m, status) => {
                let stable = m.stable;
                self.sim.metrics = Some(*m);
                self.sim.status = Some(status);
                self.complete(Step::Simulate);
                self.say(
                    if stable { Level::Info } else { Level::Warn },
                    match status {
                        Status::Diverged { t, .. } => {
                            format!("simulation diverged at t = {t:.2} s")
                        }
                        _ => "simulation finished".to_string(),
                    },
                );
            }
            SimOutput::Sweep(rows) => {
                let n = rows.len();
                self.sim.sweep = rows;
                self.say(
                    Level::Info,
                    format!("robustness sweep done: {n} variations"),
                );
            }
        }
    }
}
