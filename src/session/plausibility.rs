//! The finger work of each step of a session, for the plausibility check before it runs
//! ([`crate::sim::plausibility`]): what the experiment, the identification's extra trials,
//! the plant verification, the simulation and the robustness sweep will simulate on the
//! session's finger with its integration settings. [`check`] runs the check on a list of
//! them; the app asks before a job that would warn, `softpid run` and `softpid simulate
//! --session` print the warnings.

use super::{DataSource, Session};
use crate::experiment::PrbsKind;
use crate::sim::Scenario;
use crate::sim::plausibility::{self, Plausibility, TUNE_ON_PLANT_RUNS, VERIFY_RUNS, Work};
use crate::sim::sweep::default_variations;

/// The session's PRBS experiment.
pub fn experiment(s: &Session) -> Vec<Work> {
    vec![Work::experiment("the experiment", &s.experiment.design, 1)]
}

/// The identification's trials beyond the first (re-runs of a random design on generated
/// data; none otherwise).
pub fn identification(s: &Session) -> Vec<Work> {
    let trials = s.identification.settings.trials.max(1);
    let rerun = trials > 1
        && matches!(s.experiment.design.kind, PrbsKind::Random { .. })
        && s.experiment.source == DataSource::Generated;
    if !rerun {
        return Vec::new();
    }
    vec![Work::experiment(
        format!("the identification's {} extra trials", trials - 1),
        &s.experiment.design,
        trials - 1,
    )]
}

/// The sample time of the closed loop: the controller's, else the model's, else the
/// design's.
fn loop_ts(s: &Session) -> f64 {
    s.controller
        .result
        .as_ref()
        .map(|r| r.pid.ts)
        .or(s.identification.model.as_ref().map(|m| m.ts))
        .unwrap_or(s.experiment.design.ts)
}

/// The thesis scenario (its length does not depend on where the ramp starts).
fn thesis() -> Scenario {
    Scenario::thesis(0.0)
}

/// The plant verification: about [`VERIFY_RUNS`] thesis runs (plus [`TUNE_ON_PLANT_RUNS`]
/// with the plant tuning).
pub fn verification(s: &Session) -> Vec<Work> {
    let ts = loop_ts(s);
    let mut w = vec![Work::closed_loop(
        "the plant verification",
        &thesis(),
        ts,
        VERIFY_RUNS,
    )];
    if s.simulation.settings.tune_on_plant {
        w.push(Work::closed_loop(
            "the plant tuning",
            &thesis(),
            ts,
            TUNE_ON_PLANT_RUNS,
        ));
    }
    w
}

/// The robustness sweep: one thesis run per finger variation.
pub fn sweep(s: &Session) -> Vec<Work> {
    let setup = super::pipeline::finger_setup(s);
    vec![Work::closed_loop(
        "the robustness sweep",
        &thesis(),
        loop_ts(s),
        default_variations(&setup).len(),
    )]
}

/// The simulation step: the controller's thesis run and the baseline's (when the session
/// has one); with `with_sweep`, the robustness sweep too (as the session pipeline runs it
/// when `simulation.settings.robustness` is on).
pub fn simulation(s: &Session, with_sweep: bool) -> Vec<Work> {
    let ts = loop_ts(s);
    let runs = 1 + usize::from(s.simulation.settings.baseline_arx.is_some());
    let what = if runs == 2 {
        "the simulation with its baseline"
    } else {
        "the simulation"
    };
    let mut w = vec![Work::closed_loop(what, &thesis(), ts, runs)];
    if with_sweep {
        w.extend(sweep(s));
    }
    w
}

/// Every step of the session pipeline (`softpid run`): experiment, extra trials,
/// verification, simulation (with the sweep when the settings ask for it).
pub fn pipeline(s: &Session) -> Vec<Work> {
    let mut w = experiment(s);
    w.extend(identification(s));
    w.extend(verification(s));
    w.extend(simulation(s, s.simulation.settings.robustness));
    w
}

/// [`plausibility::check`] of `work` on the session's finger and integration settings.
pub fn check(s: &Session, work: &[Work]) -> Plausibility {
    plausibility::check(&s.finger.definition, &s.finger.sim, work)
}
