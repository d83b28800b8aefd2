//! Closed loops on an external plant: one controller on a scenario ([`run_closed_loop`]),
//! and the candidate check ([`check_candidates`]): the nominal thesis scenario (ramp, 10 s
//! hold, +0.25 cm step) for each candidate, since an external plant has no finger edits to
//! make plant cases from.
//!
//! Each run resets the plant to rest at u₀ and measures its rest ΔR r₀ there, so the reference
//! starts where this plant rests (as on the simulated finger), then runs the loop of
//! docs/architecture.md §3 with the bumpless start. A run that the plant breaks off (late reply,
//! process gone) is kept up to the failure, [`RunOutcome::Failed`] with
//! [`crate::sim::Trace::failure`] saying why; it never counts as passing.
//!
//! **Qualification on plant processes** ([`qualify_on_plants`]): the three runs of the robust
//! qualification (`crate::sim::qualify`: thesis ramp, hold and step; contact and −0.25 cm step;
//! step from the ramp's top) on the plant process itself ([`ProcessQualify`]), for the nominal
//! plant and for plant cases: each case starts the plant command with the case's finger
//! overrides appended as `--set KEY=VALUE` (the syntax of softpid's own `--set`; adapters built
//! from a finger definition, like `examples/plants/pybullet_finger.py`, take it) and runs at the
//! case's u₀. The contact's force is sized on the simulated twin (the session's finger with the
//! case's overrides: 0.1 cm open-loop there), and needs a plant whose hello declares
//! `tip_force`. Every plant runs beside its twin, so where the verdicts differ shows.
//!
//! Safety: a candidate that has not qualified on the simulated finger runs on the external
//! plant only when the caller says so (`allow_unqualified`: the CLI's `--unqualified`, the
//! TUI's confirmation); otherwise its row says it was not run and why.

use serde::{Deserialize, Serialize};

use rayon::prelude::*;

use super::process::{ExternalError, ExternalOptions, PlantCommand, ProcessPlant};
use crate::control::Pid;
use crate::sim::SimError;
use crate::sim::evaluate::FingerSetup;
use crate::sim::metrics::run_metrics;
use crate::sim::qualify::{
    PlantCase, PlantResult, QualifyPlant, StepPlan, case_setup, run_plant, run_plant_on,
};
use crate::sim::runner::{ClosedLoop, LoopOptions, RunOutcome, Trace};
use crate::sim::{CandidateResult, Evaluation, RunMetrics, Scenario};

/// One candidate on the external plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExternalRow {
    /// The candidate's name.
    pub name: String,
    /// It qualified on the simulated finger.
    pub qualified_in_simulation: bool,
    /// Its metrics on the external plant (`None`: not run).
    pub metrics: Option<RunMetrics>,
    /// Passes the nominal checks there: stable, holds still, survives the step.
    pub passes: bool,
    /// The verdict in words ("tracks …", "hunts at …", "not run: …").
    pub verdict: String,
}

/// The closed loop of `pid` on `plant`: reset to rest at `u0`, the scenario built from the
/// measured rest ΔR by `scenario_at`, limits and saturation as on the finger (the PID's limits,
/// else the plant's declared input range). Returns the evaluation and the rest ΔR.
pub fn run_closed_loop(
    plant: &mut ProcessPlant,
    pid: &Pid,
    u0: f64,
    scenario_at: &dyn Fn(f64) -> Scenario,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(Evaluation, f64), ExternalError> {
    let ts = pid.config().ts;
    let (rest, opts) = start_at_rest(plant, pid, u0)?;
    let scenario = scenario_at(rest);
    let samples = scenario.samples(ts);
    let total = samples.len();
    let name = plant.name().to_string();
    let mut cl = ClosedLoop::new(&mut *plant, pid.clone(), samples, opts).map_err(|e| {
        ExternalError::Loop {
            name,
            reason: e.to_string(),
        }
    })?;
    while !cl.is_finished() {
        cl.step_n(100);
        progress(cl.samples().len(), total);
    }
    let trace = cl.into_trace();
    let metrics = run_metrics(&trace, &scenario);
    Ok((Evaluation { trace, metrics }, rest))
}

/// Make `plant` ready for a loop of `pid` from the rest at `u0`: the sample time checked, the
/// plant reset there, its rest ΔR measured (cm, where the reference starts); the loop options
/// flag saturation at the PID's limits, else at the plant's declared input range.
pub fn start_at_rest(
    plant: &mut ProcessPlant,
    pid: &Pid,
    u0: f64,
) -> Result<(f64, LoopOptions), ExternalError> {
    plant.check_ts(pid.config().ts)?;
    plant.reset(Some(u0))?;
    let mut ch = Vec::new();
    let rest = crate::plant::Plant::measure(plant, &mut ch);
    let mut opts = LoopOptions::new(pid.config().ts, u0, pid);
    if opts.saturation.is_none() {
        let i = &plant.hello().input;
        opts.saturation = Some((i.min, i.max));
    }
    Ok((rest, opts))
}

/// A verdict in words for metrics on the external plant.
pub fn verdict(m: &RunMetrics, failure: Option<&str>) -> String {
    if let Some(f) = failure {
        return format!("the plant failed: {f}");
    }
    let clauses = m.failure_clauses("0.25 cm step");
    if clauses.is_empty() {
        format!(
            "tracks at {:.5} cm RMSE after the first flip, holds still, survives the 0.25 cm step",
            m.after_first_flip.rmse
        )
    } else {
        clauses.join("; ")
    }
}

/// The candidate check on `plant` (see the module header): the thesis scenario for each
/// candidate of `rows` from the rest at `u0`; unqualified ones only with `allow_unqualified`.
/// A plant failure ends the check (the plant is closed), and the remaining rows say so.
pub fn check_candidates(
    plant: &mut ProcessPlant,
    rows: &[CandidateResult],
    u0: f64,
    allow_unqualified: bool,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<ExternalRow> {
    let mut out = Vec::with_capacity(rows.len());
    let mut broken: Option<String> = None;
    let n = rows.len();
    for (i, c) in rows.iter().enumerate() {
        progress(i, n);
        let qualified = c.qualifies();
        let row = |metrics, passes, verdict| ExternalRow {
            name: c.candidate.name.clone(),
            qualified_in_simulation: qualified,
            metrics,
            passes,
            verdict,
        };
        if let Some(why) = &broken {
            out.push(row(None, false, format!("not run: {why}")));
            continue;
        }
        if !qualified && !allow_unqualified {
            out.push(row(
                None,
                false,
                "not run: it did not qualify on the simulated finger (confirm to run it anyway)"
                    .to_string(),
            ));
            continue;
        }
        let pid = match Pid::new(c.candidate.config.clone()) {
            Ok(p) => p,
            Err(e) => {
                out.push(row(None, false, format!("not run: {e}")));
                continue;
            }
        };
        match run_closed_loop(plant, &pid, u0, &Scenario::thesis, &mut |_, _| {}) {
            Ok((ev, _)) => {
                let failed = matches!(ev.trace.status, RunOutcome::Failed { .. });
                let m = ev.metrics;
                let passes = !failed && m.stable && m.holds_still() && m.step_ok();
                let v = verdict(&m, ev.trace.failure.as_deref());
                if failed {
                    broken = Some("the plant failed on an earlier candidate".to_string());
                }
                out.push(row(Some(m), passes, v));
            }
            Err(e) => {
                broken = Some("the plant failed on an earlier candidate".to_string());
                out.push(row(None, false, format!("not run: {e}")));
            }
        }
    }
    progress(n, n);
    out
}

/// A [`QualifyPlant`] on a plant process: every run from the plant's own rest at `u0` (reset
/// there, its rest ΔR measured); the contact's force is sized on `twin`, the simulated finger
/// the process stands for (a process cannot be asked for its equilibria).
pub struct ProcessQualify<'a> {
    /// The plant process.
    pub plant: &'a mut ProcessPlant,
    /// Operating input.
    pub u0: f64,
    /// The simulated twin (the case's finger).
    pub twin: &'a FingerSetup,
    /// Polled every 100 samples; a cancelled run ends with [`SimError::Cancelled`].
    pub cancelled: &'a (dyn Fn() -> bool + Sync),
}

impl QualifyPlant for ProcessQualify<'_> {
    fn run_from_rest(
        &mut self,
        pid: &Pid,
        at: &dyn Fn(f64) -> Scenario,
        contact: Option<(usize, f64)>,
    ) -> Result<(Trace, Scenario), SimError> {
        let plant_err = |e: ExternalError| SimError::Plant(e.to_string());
        let (rest, mut opts) = start_at_rest(self.plant, pid, self.u0).map_err(plant_err)?;
        let sc = at(rest);
        sc.validate()?;
        if let Some((k, f)) = contact {
            if !self.plant.hello().tip_force {
                return Err(SimError::Plant(format!(
                    "plant `{}` takes no tip force (its hello does not declare `tip_force`), so the contact cannot run",
                    self.plant.name()
                )));
            }
            opts.tip_force = Some((k, crate::sim::qualify::contact_tip_force(self.twin, f)));
        }
        let ts = pid.config().ts;
        let mut cl = ClosedLoop::new(&mut *self.plant, pid.clone(), sc.samples(ts), opts)?;
        while !cl.is_finished() {
            if (self.cancelled)() {
                return Err(SimError::Cancelled);
            }
            cl.step_n(100);
        }
        let trace = cl.into_trace();
        match &trace.failure {
            Some(f) => Err(SimError::Plant(f.clone())),
            None => Ok((trace, sc)),
        }
    }

    fn contact_force(&mut self) -> Result<f64, SimError> {
        crate::sim::qualify::contact_force(self.twin)
    }

    fn twin(&self) -> &FingerSetup {
        self.twin
    }
}

/// Time held at the rest input before the contact in [`open_loop_contact`] (s).
pub const CALIBRATION_BEFORE: f64 = 1.0;
/// Time held after the contact in [`open_loop_contact`] (s).
pub const CALIBRATION_AFTER: f64 = 4.0;
/// Averaging window of [`open_loop_contact`] (s).
pub const CALIBRATION_MEAN: f64 = 0.5;

/// How far the tip force `force` (total, [forward, up]) moves `plant` open-loop, cm (negative:
/// it opens the finger): the plant, at rest at `u0`, held there for
/// [`CALIBRATION_BEFORE`], then with the force for [`CALIBRATION_AFTER`]; the mean ΔR over
/// the last [`CALIBRATION_MEAN`] minus the mean over the same window before the force. On the
/// simulated finger's frictionless statics the contact moves it −0.1 cm
/// (`sim::qualify::TIP_FORCE_OPEN_LOOP_CM`); dry friction and what is left of the transient
/// after 4 s make the measured move differ (−0.105 cm on the default finger).
pub fn open_loop_contact(
    plant: &mut dyn crate::plant::Plant,
    u0: f64,
    ts: f64,
    force: [f64; 2],
) -> Result<f64, String> {
    let before = (CALIBRATION_BEFORE / ts).round() as usize;
    let after = (CALIBRATION_AFTER / ts).round() as usize;
    let w = ((CALIBRATION_MEAN / ts).round() as usize).clamp(1, before.min(after));
    let mut ch = Vec::new();
    let mut y = Vec::with_capacity(before + after);
    for k in 0..before + after {
        if k == before && !plant.set_tip_force(force) {
            return Err("the plant takes no tip force".into());
        }
        y.push(plant.measure(&mut ch));
        plant.advance(u0, ts).map_err(|e| e.to_string())?;
    }
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let d = mean(&y[y.len() - w..]) - mean(&y[before - w..before]);
    if d.is_finite() {
        Ok(d)
    } else {
        Err("the open-loop run did not stay finite".into())
    }
}

/// [`open_loop_contact`] with the contact of `twin` on the plant process `p` (reset to rest at
/// the twin's u₀ first) and on the twin; `None` where it could not be measured.
fn contact_calibration(p: &mut ProcessPlant, twin: &FingerSetup) -> (Option<f64>, Option<f64>) {
    let Ok(f) = crate::sim::qualify::contact_force(twin) else {
        return (None, None);
    };
    let force = crate::sim::qualify::contact_tip_force(twin, f);
    let ts = p.hello().ts;
    let on_plant = p
        .reset(Some(twin.u0))
        .ok()
        .and_then(|()| open_loop_contact(p, twin.u0, ts, force).ok());
    let on_twin = twin
        .at_rest()
        .ok()
        .and_then(|mut finger| open_loop_contact(&mut finger, twin.u0, ts, force).ok());
    (on_plant, on_twin)
}

/// One plant of a qualification on plant processes, beside its simulated twin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantQualification {
    /// The case ([`PlantCase::nominal`] for the plant as given).
    pub case: PlantCase,
    /// The plant command it ran (with the case's `--set` words).
    pub command: String,
    /// The plant process's name and provenance (`None`: it did not start).
    pub plant_name: Option<String>,
    /// The plant's declared input range, which the twin takes too when its finger sets none.
    pub input_range: Option<(f64, f64)>,
    /// How far the contact's force moved the plant open-loop (cm, [`open_loop_contact`];
    /// `None`: not measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_open_loop: Option<f64>,
    /// The same on the twin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twin_contact_open_loop: Option<f64>,
    /// The results on the plant process, or why they could not be had.
    pub plant: Result<PlantResult, String>,
    /// The same runs on the simulated twin.
    pub twin: Result<PlantResult, String>,
}

impl PlantQualification {
    /// Passes every check on the plant process.
    pub fn passes(&self) -> bool {
        self.plant.as_ref().is_ok_and(PlantResult::passes)
    }

    /// The plant process and the twin give the same verdict (both pass, or both fail).
    pub fn verdicts_agree(&self) -> bool {
        self.passes() == self.twin.as_ref().is_ok_and(PlantResult::passes)
    }

    /// The twin's prediction error, check by check, in words: "twin predicts ramp RMSE*
    /// 0.00040 cm for 0.00119 (×0.34), hold 2A 0.00000 for 0.00004 cm, contact 0.00047 for
    /// 0.00013 cm; the checks the plant fails and the twin passes: …" (`None` unless both ran).
    pub fn prediction(&self) -> Option<String> {
        let (p, t) = (self.plant.as_ref().ok()?, self.twin.as_ref().ok()?);
        let (rp, rt) = (
            p.thesis.after_first_flip.rmse,
            t.thesis.after_first_flip.rmse,
        );
        let ratio = if rp > 0.0 {
            format!(" (×{:.2})", rt / rp)
        } else {
            String::new()
        };
        let two_a = |r: &PlantResult| r.thesis.hold.map(|h| h.line_ptp());
        let mut out = format!("twin predicts ramp RMSE* {rt:.5} cm for the plant's {rp:.5}{ratio}");
        if let (Some(a), Some(b)) = (two_a(t), two_a(p)) {
            out.push_str(&format!(", hold 2A {a:.5} for {b:.5} cm"));
        }
        if let (Some(a), Some(b)) = (
            t.contact.and_then(|c| c.max_error_after),
            p.contact.and_then(|c| c.max_error_after),
        ) {
            out.push_str(&format!(", contact {a:.5} for {b:.5} cm"));
        }
        let twin_fails = t.failures();
        let missed: Vec<String> = p
            .failures()
            .into_iter()
            .filter(|f| !twin_fails.contains(f))
            .collect();
        if !missed.is_empty() {
            out.push_str(&format!(
                "; the plant fails where the twin passes: {} — recalibrate the twin with this data",
                missed.join("; ")
            ));
        }
        Some(out)
    }
}

/// `command` for `case`: its finger overrides appended as `--set KEY=VALUE` words.
pub fn case_command(command: &PlantCommand, case: &PlantCase) -> PlantCommand {
    let mut c = command.clone();
    for (k, v) in &case.overrides {
        let word = format!("{k}={v}");
        c.line.push_str(" --set ");
        c.line
            .push_str(&shlex::try_quote(&word).map_or_else(|_| word.clone(), |q| q.into_owned()));
        c.args.push("--set".into());
        c.args.push(word);
    }
    c
}

/// Qualify `pid` on plant processes (see the module header): the nominal plant (`command` at
/// `twin.u0`) and each of `cases`, two processes at a time, each beside the same runs on its
/// simulated twin. `done(k, n, case)` is called as each plant finishes; once `cancelled`, the
/// running plants stop within 100 samples and the rest are not started.
pub fn qualify_on_plants(
    command: &PlantCommand,
    opts: &ExternalOptions,
    twin: &FingerSetup,
    pid: &Pid,
    cases: &[PlantCase],
    done: &(dyn Fn(usize, usize, &str) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Vec<PlantQualification> {
    let mut all = vec![PlantCase::nominal()];
    all.extend(cases.iter().cloned());
    let n = all.len();
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let ts = pid.config().ts;
    let mut out = Vec::with_capacity(n);
    for chunk in all.chunks(2) {
        let rows: Vec<PlantQualification> = chunk
            .par_iter()
            .map(|case| {
                let cmd = case_command(command, case);
                let setup = case_setup(twin, case).map_err(|e| e.to_string());
                let started = match &setup {
                    Err(e) => Err(e.clone()),
                    Ok(_) if cancelled() => Err("cancelled".to_string()),
                    Ok(s) => {
                        ProcessPlant::start_for(&cmd, opts, ts, s.u0).map_err(|e| e.to_string())
                    }
                };
                // The twin takes the tighter of its own and the plant's declared input range,
                // so both clamp alike and a difference is the plant's physics.
                let twin_setup = setup.map(|mut s| {
                    if let Ok(p) = &started {
                        let i = &p.hello().input;
                        let (lo, hi) = crate::plant::FingerDef::tighter_range(
                            s.def.input_range(),
                            (i.min, i.max),
                        );
                        s.def.actuation.u_min = Some(lo);
                        s.def.actuation.u_max = Some(hi);
                    }
                    s
                });
                // The controller meets that range too (limits and anti-windup).
                let pid = &match twin_setup.as_ref().ok().and_then(|s| s.def.input_range()) {
                    Some(r) => Pid::new(pid.config().clone().limited_to(Some(r)))
                        .unwrap_or_else(|_| pid.clone()),
                    None => pid.clone(),
                };
                let twin_result = twin_setup
                    .as_ref()
                    .map_err(Clone::clone)
                    .and_then(|s| run_plant(s, pid).map_err(|e| e.to_string()));
                let mut contact_moves = (None, None);
                let (plant_name, input_range, plant) = match (started, &twin_setup) {
                    (Err(e), _) => (None, None, Err(e)),
                    (Ok(_), Err(e)) => (None, None, Err(e.clone())),
                    (Ok(mut p), Ok(s)) => {
                        let i = &p.hello().input;
                        let range = Some((i.min, i.max));
                        let r = run_plant_on(
                            &mut ProcessQualify {
                                plant: &mut p,
                                u0: s.u0,
                                twin: s,
                                cancelled,
                            },
                            pid,
                        )
                        .map_err(|e| e.to_string());
                        // The contact's size on this plant and on its twin, open-loop.
                        if p.hello().tip_force && !cancelled() {
                            contact_moves = contact_calibration(&mut p, s);
                        }
                        p.close();
                        (Some(p.describe()), range, r)
                    }
                };
                let k = finished.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                done(k, n, &case.name);
                PlantQualification {
                    case: case.clone(),
                    command: cmd.line,
                    plant_name,
                    input_range,
                    contact_open_loop: contact_moves.0,
                    twin_contact_open_loop: contact_moves.1,
                    plant,
                    twin: twin_result,
                }
            })
            .collect();
        out.extend(rows);
    }
    out
}

/// A qualification on plant processes as a session keeps it
/// (`verification.on_plant`): which controller, on which plant command, and every plant's
/// results beside its twin's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantCheck {
    /// The controller qualified (the adopted candidate's name, or the Tune step's).
    pub controller: String,
    /// Its configuration (the check is stale once the session's controller differs).
    pub config: crate::control::PidConfig,
    /// The plant command (without the cases' `--set` words).
    pub command: String,
    /// The nominal plant first, then the cases.
    pub rows: Vec<PlantQualification>,
}

impl PlantCheck {
    /// Every plant ran and passed.
    pub fn all_pass(&self) -> bool {
        self.rows.iter().all(PlantQualification::passes)
    }

    /// "10 of 10 plants pass on the plant; the twin's verdict differs on 0".
    pub fn summary(&self) -> String {
        let pass = self.rows.iter().filter(|r| r.passes()).count();
        let differ = self.rows.iter().filter(|r| !r.verdicts_agree()).count();
        format!(
            "{pass} of {} plants pass on the plant; the twin's verdict differs on {differ}",
            self.rows.len()
        )
    }
}

/// Column heads of [`result_cells`].
pub const RESULT_HEAD: [&str; 7] = [
    "rmse>flip",
    "hold 2A",
    "rest",
    "down",
    "top",
    "contact",
    "verdict",
];

/// One plant's (or twin's) results as table cells, under [`RESULT_HEAD`]: the ramp RMSE after
/// the first flip and the hold's 2A (cm, 5 decimals), the thesis step from the rest, the step
/// after the contact and the step from the ramp's top, as laid inside the reachable band
/// (+0.25, −0.25, +0.25 cm when they fit; `ok`, `DIVERGES`, `SAT`: failed with the input
/// saturated, `FAILS`, `—`: not run or beyond the range), the contact's largest |mean error| from
/// 2 s after it (cm), the verdict ("passes" or the failures); an error fills the verdict.
pub fn result_cells(r: &Result<PlantResult, String>) -> [String; 7] {
    let step = |s: Option<crate::sim::metrics::StepCheck>| match s {
        Some(s) if s.ok => "ok".to_string(),
        Some(s) if s.diverged => "DIVERGES".to_string(),
        Some(s)
            if s.saturated_fraction > 0.0
                || s.saturated_s > crate::sim::metrics::STEP_SATURATION_MAX =>
        {
            "SAT".to_string()
        }
        Some(_) => "FAILS".to_string(),
        None => "—".to_string(),
    };
    match r {
        Err(e) => {
            let d = || "—".to_string();
            [d(), d(), d(), d(), d(), d(), format!("could not run: {e}")]
        }
        Ok(p) => {
            let m = &p.thesis;
            [
                format!("{:.5}", m.after_first_flip.rmse),
                m.hold
                    .as_ref()
                    .map_or("—".to_string(), |h| format!("{:.5}", h.line_ptp())),
                step(m.step),
                step(p.step_down),
                step(p.step_top),
                p.contact
                    .and_then(|c| c.max_error_after)
                    .map_or("—".to_string(), |e| format!("{e:.5}")),
                if p.passes() {
                    "passes".to_string()
                } else {
                    p.failures().join("; ")
                },
            ]
        }
    }
}

/// "the contact moves it −0.0412 cm open-loop (twin −0.0398 cm)", when measured.
pub fn contact_size(r: &PlantQualification) -> Option<String> {
    let p = r.contact_open_loop?;
    Some(match r.twin_contact_open_loop {
        Some(t) => format!("the contact moves it {p:.4} cm open-loop (twin {t:.4} cm)"),
        None => format!("the contact moves it {p:.4} cm open-loop"),
    })
}

/// The text table of `check`: per plant two lines (the plant process, then its simulated
/// twin) of [`result_cells`], the plants whose verdicts differ marked, and the summary.
pub fn qualification_table(check: &PlantCheck) -> String {
    use std::fmt::Write as _;
    let line = |who: &str, r: &Result<PlantResult, String>| -> String {
        let c = result_cells(r);
        if r.is_err() {
            return format!("  {who:<7} {}", c[6]);
        }
        format!(
            "  {who:<7} {:>9} {:>9} {:>6} {:>6} {:>6} {:>9}  {}",
            c[0], c[1], c[2], c[3], c[4], c[5], c[6]
        )
    };
    let declared = check
        .rows
        .iter()
        .find_map(|r| r.input_range)
        .map_or(String::new(), |r| {
            format!(" (declared: {})", crate::sim::reach::range_text(r))
        });
    let plan = check.rows.iter().find_map(|r| {
        r.twin
            .as_ref()
            .ok()
            .map(|t| t.plan.clone().unwrap_or_else(StepPlan::as_asked))
    });
    let plan = plan.unwrap_or_else(StepPlan::as_asked);
    let h = |l: &crate::sim::reach::Laid| {
        l.height()
            .map_or("beyond the range".to_string(), crate::sim::reach::signed)
    };
    let mut out = format!(
        "qualification of {} on `{}` (plant) beside the session's finger (twin)\n\
         ramp RMSE after the first flip and hold 2A in cm; steps {} from the rest, {} from the rest, {} from the ramp's top;\n\
         contact: largest |mean error| from 2 s after it (≤ 0.005 cm to recover); SAT: a step failed with the input saturated\n\
         the twin and the controller take the tighter of the finger's and the plant's input range{declared}\n",
        check.controller,
        check.command,
        h(&plan.thesis),
        h(&plan.down),
        h(&plan.top),
    );
    for n in &plan.notes {
        let _ = writeln!(out, "{n}");
    }
    let _ = write!(
        out,
        "\n{:<9} {:>9} {:>9} {:>6} {:>6} {:>6} {:>9}  {}\n",
        "",
        RESULT_HEAD[0],
        RESULT_HEAD[1],
        RESULT_HEAD[2],
        RESULT_HEAD[3],
        RESULT_HEAD[4],
        RESULT_HEAD[5],
        RESULT_HEAD[6],
    );
    for r in &check.rows {
        let _ = writeln!(
            out,
            "{}{}",
            r.case.name,
            if r.verdicts_agree() {
                ""
            } else {
                "  (the verdicts differ)"
            }
        );
        let _ = writeln!(out, "{}", line("plant", &r.plant));
        let _ = writeln!(out, "{}", line("twin", &r.twin));
        if let Some(c) = contact_size(r) {
            let _ = writeln!(out, "  {c}");
        }
        if let Some(p) = r.prediction() {
            let _ = writeln!(out, "  {p}");
        }
    }
    let _ = writeln!(out, "\n{}", check.summary());
    out
}
