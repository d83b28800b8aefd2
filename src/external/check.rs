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
//! Safety: a candidate that has not qualified on the simulated finger runs on the external
//! plant only when the caller says so (`allow_unqualified`: the CLI's `--unqualified`, the
//! TUI's confirmation); otherwise its row says it was not run and why.

use serde::{Deserialize, Serialize};

use super::process::{ExternalError, ProcessPlant};
use crate::control::Pid;
use crate::sim::metrics::run_metrics;
use crate::sim::runner::{ClosedLoop, LoopOptions, RunOutcome};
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
