//! Re-running a session's steps from its settings and seeds.
//!
//! Each function computes one step's result from the session's inputs with the core layers
//! (no I/O) and writes it back into the session; [`run_all`] runs every step in order. Since
//! every core step is deterministic for its inputs and seeds, running a step again on a
//! loaded session reproduces the stored result bit for bit — [`check_reproducible`] does
//! exactly that and names the first step that differs.

use std::ops::Range;

use rayon::prelude::*;
use thiserror::Error;

use super::{
    Adoption, AdoptionKind, BaselineResult, ControllerResult, ControllerSettings, DataSource,
    RobustnessRow, Session, SimulationResult, finite,
};
use crate::control::design::design;
use crate::control::{Pid, PidConfig, Tf};
use crate::experiment::{Dataset, PrbsDesign, PrbsKind, run_design};
use crate::ident::order_table::{OrderTable, Stat, TableSpec, order_table};
use crate::ident::{FitOptions, Model, Structure};
use crate::plant::Finger;
use crate::sim::candidates::{CandidateModels, NamedModel, baseline_config, fit_baseline};
use crate::sim::sweep::{default_variations, sweep};
use crate::sim::{Evaluation, FingerSetup, Scenario};

/// The thesis ramp slope for the stored ramp error, cm/s (docs/architecture.md §3).
pub const RAMP_SLOPE: f64 = crate::control::design::RAMP_SLOPE;

/// Why a step could not run.
#[derive(Debug, Error)]
pub enum StepError {
    /// A step needs the result of an earlier one.
    #[error("the {step} step needs {missing} first")]
    Missing {
        /// The step.
        step: &'static str,
        /// What is missing.
        missing: &'static str,
    },
    /// The step failed.
    #[error("the {step} step failed: {msg}")]
    Failed {
        /// The step.
        step: &'static str,
        /// Why.
        msg: String,
    },
}

fn failed(step: &'static str) -> impl Fn(String) -> StepError {
    move |msg| StepError::Failed { step, msg }
}

/// Run the experiment on the session's finger with its design; stores the dataset.
/// Imported datasets are left as they are.
pub fn run_experiment(s: &mut Session) -> Result<(), StepError> {
    if s.experiment.source != DataSource::Generated {
        return Ok(());
    }
    let f = failed("experiment");
    let mut finger =
        Finger::new(&s.finger.definition, &s.finger.sim).map_err(|e| f(e.to_string()))?;
    let name = s
        .finger
        .source
        .clone()
        .unwrap_or_else(|| s.finger.definition.name.clone());
    let d =
        run_design(&mut finger, &s.experiment.design, Some(&name)).map_err(|e| f(e.to_string()))?;
    s.experiment.dataset = Some(d);
    Ok(())
}

/// The estimation and validation rows of a record of `len` rows after `warmup` rows.
pub fn split_rows(
    len: usize,
    warmup: usize,
    fraction: f64,
) -> (Range<usize>, Option<Range<usize>>) {
    let w = warmup.min(len);
    let n_est = ((len - w) as f64 * fraction).round() as usize;
    let end = (w + n_est).min(len);
    let val = (end + 1 < len).then_some(end..len);
    (w..end, val)
}

/// The trial datasets of the order table: the session's dataset, then the design re-run
/// with PRBS seeds + 1, + 2, … (generated random designs only).
pub fn trial_datasets(s: &Session) -> Result<Vec<Dataset>, StepError> {
    trial_datasets_until(s, &|| false)
}

/// [`trial_datasets`] whose experiments stop at their next sample once `cancelled` says so
/// (the identification then fails "cancelled").
pub fn trial_datasets_until(
    s: &Session,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<Dataset>, StepError> {
    let f = failed("identification");
    let ds = s.experiment.dataset.as_ref().ok_or(StepError::Missing {
        step: "identification",
        missing: "a dataset (run the experiment)",
    })?;
    let n = s.identification.settings.trials.max(1);
    if n == 1 {
        return Ok(vec![ds.clone()]);
    }
    let PrbsKind::Random { seed } = s.experiment.design.kind else {
        return Err(f(
            "more than one trial needs a random PRBS design (the seed varies per trial)".into(),
        ));
    };
    if s.experiment.source != DataSource::Generated {
        return Err(f(
            "more than one trial needs generated data (imported data is one trial)".into(),
        ));
    }
    let extra: Vec<Result<Dataset, StepError>> = (1..n)
        .into_par_iter()
        .map(|i| {
            let design = PrbsDesign {
                kind: PrbsKind::Random {
                    seed: seed.wrapping_add(i as u64),
                },
                ..s.experiment.design.clone()
            };
            let mut finger =
                Finger::new(&s.finger.definition, &s.finger.sim).map_err(|e| f(e.to_string()))?;
            let mut plant = crate::plant::Cancellable {
                plant: &mut finger,
                cancelled,
            };
            run_design(&mut plant, &design, Some(&s.finger.definition.name)).map_err(|e| {
                f(if cancelled() {
                    "cancelled".to_string()
                } else {
                    e.to_string()
                })
            })
        })
        .collect();
    if cancelled() {
        return Err(f("cancelled".into()));
    }
    let mut out = vec![ds.clone()];
    for d in extra {
        out.push(d?);
    }
    Ok(out)
}

fn finite_stat(s: &mut Option<Stat>) {
    if s.is_some_and(|v| !(v.mean.is_finite() && v.std.is_finite())) {
        *s = None;
    }
}

/// A table as a session stores it: per-trial cells dropped, statistics that are not finite
/// numbers removed.
pub fn sanitise_table(t: &mut OrderTable) {
    for r in &mut t.rows {
        for st in [
            &mut r.aic,
            &mut r.bic,
            &mut r.fpe,
            &mut r.rmse,
            &mut r.fit,
            &mut r.val_rmse,
            &mut r.val_fit,
        ] {
            finite_stat(st);
        }
    }
    t.cells.clear();
}

/// Drop statistics that are not finite numbers (a session file holds none).
pub fn sanitise_model(m: &mut Model) {
    if m.std.as_ref().is_some_and(|sd| {
        sd.a.iter()
            .chain(&sd.b)
            .chain(&sd.c)
            .any(|v| !(v.is_finite() && *v >= 0.0))
    }) {
        m.std = None;
    }
    if m.covariance.iter().flatten().any(|v| !v.is_finite()) {
        m.covariance.clear();
    }
    if m.loss.is_some_and(|v| !v.is_finite()) {
        m.loss = None;
    }
}

/// The order table's specification of the session's identification settings on `data`
/// (its estimation and validation rows).
pub fn table_spec(s: &Session, data: &Dataset) -> TableSpec {
    let set = &s.identification.settings;
    let (est, val) = split_rows(data.len(), data.warmup, set.estimation_fraction);
    TableSpec {
        structure: set.structure,
        orders: (set.min_order..=set.max_order).collect(),
        nc_mode: set.nc_mode,
        nk: set.nk,
        estimation: Some(est),
        validation: val,
        detrend: set.detrend,
        ..TableSpec::default()
    }
}

/// The one exact refit of a table order: order `n` of `spec` with delay `nk` on `data`, by
/// the exact likelihood at the default tolerance, statistics that are not finite dropped.
/// Identification, the app's order choice and the verification's neighbour models call it.
pub fn refit(
    spec: &TableSpec,
    n: usize,
    nk: usize,
    data: &Dataset,
) -> Result<Model, crate::ident::IdentError> {
    let exact = TableSpec {
        exact: true,
        tolerance: FitOptions::default().tolerance,
        ..spec.clone()
    };
    let mut m = exact.fit(n, nk, data)?;
    sanitise_model(&mut m);
    Ok(m)
}

/// The name a model has in the candidate table: `ARMAX(n)` (na = n) or `ARX(na,nb)`.
pub fn model_name(m: &Model) -> String {
    match m.structure {
        Structure::Armax => format!("ARMAX({})", m.na()),
        Structure::Arx => format!("ARX({},{})", m.na(), m.nb()),
    }
}

/// Identify: the order table over the settings' orders and trials, then the chosen order
/// (the user's, else the recommended one) refit on trial 0 by the exact likelihood. Stores
/// the table and the model.
pub fn identify(s: &mut Session) -> Result<(), StepError> {
    let f = failed("identification");
    let trials = trial_datasets(s)?;
    let set = &s.identification.settings;
    let spec = table_spec(s, &trials[0]);
    let mut table = order_table(&spec, &trials, &|_| {}).map_err(|e| f(e.to_string()))?;
    let chosen = match set.order {
        Some(n) => n,
        None => table
            .recommended
            .as_ref()
            .map(|r| r.n)
            .ok_or_else(|| f("no order could be fitted".into()))?,
    };
    let model = refit(&spec, chosen, table.nk, &trials[0]).map_err(|e| f(e.to_string()))?;
    sanitise_table(&mut table);
    s.identification.order_table = Some(table);
    s.identification.model = Some(model);
    Ok(())
}

/// Tune the controller on the session's model with its settings
/// ([`crate::control::design::design`]); stores the result.
pub fn tune(s: &mut Session) -> Result<(), StepError> {
    let f = failed("tuning");
    let model = s.identification.model.as_ref().ok_or(StepError::Missing {
        step: "tuning",
        missing: "an identified model",
    })?;
    let plant = Tf::from_model(model).map_err(|e| f(e.to_string()))?;
    // The controller meets the finger's input range (docs/architecture.md §3.12).
    let settings = s
        .controller
        .settings
        .clone()
        .honouring(s.finger.definition.input_range());
    let d = design(&plant, &settings, &[]).map_err(|e| f(e.to_string()))?;
    s.controller.settings = settings;
    s.controller.result = Some(ControllerResult::of_design(&d));
    Ok(())
}

/// The session's finger as the closed-loop runner's setup (definition, settings, u₀).
pub fn finger_setup(s: &Session) -> FingerSetup {
    FingerSetup {
        def: s.finger.definition.clone(),
        settings: s.finger.sim.clone(),
        u0: s.simulation.settings.u0,
    }
}

/// The baseline ARX model of the session: [`fit_baseline`] of ARX(na, nb) on the session's
/// dataset, detrended per the identification settings, with the order table's delay (or the
/// delay estimated from the data).
pub fn baseline_model(s: &Session, na: usize, nb: usize) -> Result<Model, StepError> {
    let f = failed("simulation");
    let ds = s.experiment.dataset.as_ref().ok_or(StepError::Missing {
        step: "simulation",
        missing: "a dataset (run the experiment)",
    })?;
    let nk = s
        .identification
        .settings
        .nk
        .or(s.identification.order_table.as_ref().map(|t| t.nk));
    let mut m = fit_baseline(ds, (na, nb), nk, s.identification.settings.detrend)
        .map_err(|e| f(e.to_string()))?
        .model;
    sanitise_model(&mut m);
    Ok(m)
}

/// The baseline of the session's simulation settings run on `setup`'s finger in `scenario`
/// (`None` when the settings ask for no baseline). The Simulate step and [`simulate`] call it.
pub fn baseline_result(
    s: &Session,
    setup: &FingerSetup,
    scenario: &Scenario,
) -> Result<Option<BaselineResult>, StepError> {
    baseline_result_until(s, setup, scenario, &|| false)
}

/// [`baseline_result`] whose run stops at its next sample once `cancelled` says so.
pub fn baseline_result_until(
    s: &Session,
    setup: &FingerSetup,
    scenario: &Scenario,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<BaselineResult>, StepError> {
    let f = failed("simulation");
    let Some((na, nb)) = s.simulation.settings.baseline_arx else {
        return Ok(None);
    };
    let model = baseline_model(s, na, nb)?;
    let cfg = baseline_config(&model, &format!("ARX({na},{nb})"))
        .map_err(|e| f(e.to_string()))?
        .limited_to(setup.def.input_range());
    let bpid = Pid::new(cfg.clone()).map_err(|e| f(e.to_string()))?;
    let evaluation = setup
        .simulate_until(&bpid, scenario, cancelled)
        .map_err(|e| f(e.to_string()))?;
    Ok(Some(BaselineResult {
        model,
        pid: cfg,
        evaluation,
    }))
}

/// The models the candidates are designed on: the session's model (the recommended or
/// chosen order), its order-table neighbours n ± 1 refit exactly ([`refit`], ARMAX tables
/// only), and the baseline ARX model.
pub fn candidate_models(s: &Session) -> Result<CandidateModels, StepError> {
    let f = failed("verification");
    let model = s.identification.model.as_ref().ok_or(StepError::Missing {
        step: "verification",
        missing: "an identified model",
    })?;
    let ds = s.experiment.dataset.as_ref().ok_or(StepError::Missing {
        step: "verification",
        missing: "a dataset (run the experiment)",
    })?;
    let mut neighbours = Vec::new();
    if let Some(t) = &s.identification.order_table {
        let spec = table_spec(s, ds);
        let n = model.na();
        let in_table = |k: usize| t.rows.iter().any(|r| r.n == k);
        let ks: Vec<usize> = [n.checked_sub(1), Some(n + 1)]
            .into_iter()
            .flatten()
            .filter(|&k| k >= 1 && in_table(k))
            .collect();
        let fits: Vec<Result<Model, crate::ident::IdentError>> =
            ks.par_iter().map(|&k| refit(&spec, k, t.nk, ds)).collect();
        for m in fits {
            let m = m.map_err(|e| f(e.to_string()))?;
            neighbours.push(NamedModel {
                name: model_name(&m),
                model: m,
            });
        }
    }
    let (na, nb) = s.simulation.settings.baseline_arx.unwrap_or((2, 2));
    let baseline = baseline_model(s, na, nb)?;
    Ok(CandidateModels {
        recommended: NamedModel {
            name: model_name(model),
            model: model.clone(),
        },
        neighbours,
        baseline: Some(NamedModel {
            name: format!("ARX({na},{nb})"),
            model: baseline,
        }),
    })
}

/// The plant verification ([`crate::sim::verify`]): every candidate designed on
/// [`candidate_models`], plus `user` (the user's own controller, usually the Tune step's),
/// on the session's finger in the thesis scenario; stores the table and clears any
/// adoption. `progress(done, total)` per candidate; `cancelled` stops it early.
pub fn verify_with(
    s: &mut Session,
    user: Option<&PidConfig>,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<(), StepError> {
    let f = failed("verification");
    let models = candidate_models(s)?;
    let setup = finger_setup(s);
    let tune_on_plant = s.simulation.settings.tune_on_plant;
    let mut v = crate::sim::verify(&setup, &models, user, tune_on_plant, progress, cancelled)
        .map_err(|e| f(e.to_string()))?;
    for m in std::iter::once(&mut v.models.recommended)
        .chain(v.models.neighbours.iter_mut())
        .chain(v.models.baseline.iter_mut())
    {
        sanitise_model(&mut m.model);
    }
    for c in &mut v.candidates {
        finite::sanitise_metrics(&mut c.metrics);
        if let Some(m) = &mut c.model_metrics {
            finite::sanitise_metrics(m);
        }
        if let Some(r) = &mut c.robust {
            if let Some(n) = &mut r.nominal {
                finite::sanitise_metrics(&mut n.thesis);
            }
            for x in &mut r.cases {
                if let Ok(p) = &mut x.result {
                    finite::sanitise_metrics(&mut p.thesis);
                }
            }
        }
    }
    s.verification.result = Some(v);
    s.verification.adopted = None;
    Ok(())
}

/// [`verify_with`] with the session's tuned controller as the user's row.
pub fn verify(s: &mut Session) -> Result<(), StepError> {
    let user = s.controller.result.as_ref().map(|r| r.pid.clone());
    verify_with(s, user.as_ref(), &|_, _| {}, &|| false)
}

/// Adopt a row of the verification table as the session's controller: `Some(i)` the user's
/// choice, `None` the recommended one. The controller settings become the candidate's
/// structure and gains ([`ControllerSettings::of_config`]) and the tuning is re-run on the
/// session's model, so Tune analyses it, Simulate runs it and the report and the C export
/// carry it. With `None` and no qualifying candidate the tuned controller stays, recorded as
/// NOT VERIFIED.
pub fn adopt(s: &mut Session, choice: Option<usize>) -> Result<(), StepError> {
    let f = failed("verification");
    // A check on an external plant was of the controller adopted before.
    s.verification.on_plant = None;
    let v = s.verification.result.as_ref().ok_or(StepError::Missing {
        step: "verification",
        missing: "the candidate table (run the verification)",
    })?;
    let pick = choice.or(v.recommended);
    let Some(i) = pick else {
        let name = s
            .controller
            .result
            .as_ref()
            .map(|_| describe_method(&s.controller.settings))
            .unwrap_or_else(|| "no controller".into());
        let verdict = none_qualified_verdict(v);
        s.verification.adopted = Some(Adoption {
            kind: AdoptionKind::NoneQualified,
            candidate: None,
            name,
            verified: false,
            verdict,
        });
        return Ok(());
    };
    let c = v.candidates.get(i).ok_or_else(|| {
        f(format!(
            "there is no candidate {i} (the table has {})",
            v.candidates.len()
        ))
    })?;
    let kind = if Some(i) == v.recommended {
        AdoptionKind::Recommended
    } else {
        AdoptionKind::ChosenByUser
    };
    let verdict = c.verdict();
    let adoption = Adoption {
        kind,
        candidate: Some(i),
        name: c.candidate.name.clone(),
        verified: verdict.qualifies,
        verdict: verdict.text(),
    };
    s.controller.settings = ControllerSettings::of_config(&c.candidate.config);
    tune(s)?;
    // The optimiser's trade-off was for the Tune step's controller structure.
    s.controller.tradeoff.clear();
    s.verification.adopted = Some(adoption);
    Ok(())
}

/// Why no candidate qualifies, in words: the actuator range first when the thesis ramp leaves
/// its reach or every candidate saturates on it (naming the range and the input needed).
fn none_qualified_verdict(v: &crate::sim::Verification) -> String {
    let range = v.range.map(crate::sim::reach::range_text);
    if let Some(why) = &v.reach {
        return format!("no candidate can track inside the actuator range: {why}");
    }
    let all_saturate = !v.candidates.is_empty()
        && v.candidates
            .iter()
            .all(|c| c.metrics.saturates_on_reference());
    match range {
        Some(r) if all_saturate => format!(
            "no candidate tracks inside the actuator range {r}: every one saturates on the ramp (the finger needs more input than the range gives)"
        ),
        _ => "no candidate qualifies: every one hunts, diverges, saturates, fails a step or is unstable on its model".into(),
    }
}

/// The tuning method in words ("zn-pid rule", "optimiser", "manual gains").
pub fn describe_method(set: &ControllerSettings) -> String {
    match &set.method {
        crate::control::design::TuningMethod::Rule { rule } => format!("{} rule", rule.name()),
        crate::control::design::TuningMethod::Optimise { .. } => "optimiser".into(),
        crate::control::design::TuningMethod::Manual { .. } => "manual gains".into(),
    }
}

fn finite_or(step: &'static str, what: &str, e: &Evaluation) -> Result<(), StepError> {
    finite::check(e).map_err(|x| StepError::Failed {
        step,
        msg: format!(
            "the {what} run produced a value that is not a finite number at {}",
            x.path
        ),
    })
}

/// The simulation's scenario on `setup`'s finger: the thesis scenario from its rest ΔR, its
/// step laid inside the reachable band; refused (naming the input it needs and the u₀ that
/// centres it) when the ramp leaves the band (docs/architecture.md §3.12). The Simulate step
/// (both front ends), the sweep and [`simulate`] call it.
pub fn simulation_scenario(setup: &FingerSetup) -> Result<Scenario, StepError> {
    let f = failed("simulation");
    let scenario = setup.thesis_scenario().map_err(|e| f(e.to_string()))?;
    let what = format!(
        "the thesis ramp from u₀ = {}",
        crate::sim::reach::short(setup.u0)
    );
    match setup
        .check_reach(&scenario, &what)
        .map_err(|e| f(e.to_string()))?
    {
        Ok(()) => Ok(scenario),
        Err(u) => Err(f(u.to_string())),
    }
}

/// Run the session's controller on the finger in the thesis scenario (and the baseline, and
/// the robustness sweep, per the settings); stores the result.
pub fn simulate(s: &mut Session) -> Result<(), StepError> {
    let f = failed("simulation");
    let r = s.controller.result.as_ref().ok_or(StepError::Missing {
        step: "simulation",
        missing: "a tuned controller",
    })?;
    let pid = Pid::new(r.pid.clone()).map_err(|e| f(e.to_string()))?;
    let setup = finger_setup(s);
    let rest = setup.rest_delta_r().map_err(|e| f(e.to_string()))?;
    let static_gain = setup.static_gain().map_err(|e| f(e.to_string()))?;
    let scenario = simulation_scenario(&setup)?;
    let controller = setup
        .simulate(&pid, &scenario)
        .map_err(|e| f(e.to_string()))?;
    finite_or("simulation", "controller", &controller)?;
    let baseline = baseline_result(s, &setup, &scenario)?;
    if let Some(b) = &baseline {
        finite_or("simulation", "baseline", &b.evaluation)?;
    }
    let robustness = if s.simulation.settings.robustness {
        let vars = default_variations(&setup);
        sweep(&setup, &pid, &scenario, &vars, &|_, _| {}, &|| false)
            .map_err(|e| f(e.to_string()))?
            .into_iter()
            .map(|row| {
                let (metrics, error) = match row.result {
                    Ok(m) if finite::check(&m).is_ok() => (Some(m), None),
                    Ok(_) => (
                        None,
                        Some(
                            "the metrics are not finite numbers (the run diverged early)"
                                .to_string(),
                        ),
                    ),
                    Err(e) => (None, Some(e)),
                };
                RobustnessRow {
                    name: row.variation.name,
                    overrides: row.variation.overrides,
                    metrics,
                    error,
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    s.simulation.result = Some(SimulationResult {
        rest_delta_r: rest,
        static_gain,
        scenario,
        controller,
        baseline,
        robustness,
        plant: None,
    });
    Ok(())
}

/// Run every step in order: experiment, identification, tuning, the plant verification
/// with the recommended candidate adopted (the tuned design, flagged NOT VERIFIED, when none
/// qualifies), simulation of the adopted controller.
pub fn run_all(s: &mut Session) -> Result<(), StepError> {
    run_experiment(s)?;
    identify(s)?;
    tune(s)?;
    verify(s)?;
    adopt(s, None)?;
    // A thesis ramp beyond the actuator's reach is refused by the simulation; the adoption's
    // verdict (NOT VERIFIED) already says why and which operating point centres it.
    if s.verification
        .result
        .as_ref()
        .is_some_and(|v| v.reach.is_some())
    {
        return Ok(());
    }
    simulate(s)?;
    Ok(())
}

/// The example session (`sessions/example.json`): the default thesis scenario with every
/// step run, no timestamps (so it is generated identically every time).
pub fn example_session() -> Result<Session, StepError> {
    let mut s = Session::default_scenario();
    s.name = "example".into();
    s.notes = "The default thesis scenario on assets/fingers/somo-finger.toml with every step run. Regenerate with `SOFTPID_REGENERATE_EXAMPLE=1 cargo test --test session_example`; do not edit by hand.".into();
    run_all(&mut s)?;
    Ok(s)
}

/// Re-run every stored step of `s` on a copy and compare bit for bit; `Err` names the first
/// step whose result differs (or fails).
pub fn check_reproducible(s: &Session) -> Result<(), String> {
    let mut r = s.clone();
    if s.experiment.source == DataSource::Generated && s.experiment.dataset.is_some() {
        run_experiment(&mut r).map_err(|e| e.to_string())?;
        if r.experiment.dataset != s.experiment.dataset {
            return Err("experiment.dataset differs when the experiment is run again".into());
        }
    }
    if s.identification.order_table.is_some() {
        identify(&mut r).map_err(|e| e.to_string())?;
        if r.identification != s.identification {
            return Err(
                "identification (order table or model) differs when it is run again".into(),
            );
        }
    }
    if s.controller.result.is_some() {
        tune(&mut r).map_err(|e| e.to_string())?;
        if r.controller.result != s.controller.result {
            return Err("controller.result differs when the tuning is run again".into());
        }
    }
    if let Some(v) = &s.verification.result {
        // The table is re-run with the user's row as stored (after an adoption the Tune
        // settings hold the adopted controller, not the one that was verified as the user's).
        let user = v
            .candidates
            .last()
            .filter(|c| c.candidate.name == crate::sim::candidates::USER_CANDIDATE)
            .map(|c| c.candidate.config.clone());
        let adopted = s.verification.adopted.clone();
        let controller = r.controller.clone();
        verify_with(&mut r, user.as_ref(), &|_, _| {}, &|| false).map_err(|e| e.to_string())?;
        if r.verification.result != s.verification.result {
            return Err("verification.result differs when the candidates are run again".into());
        }
        if let Some(a) = adopted {
            let choice = match a.kind {
                AdoptionKind::ChosenByUser => a.candidate,
                _ => None,
            };
            if a.kind == AdoptionKind::NoneQualified {
                r.controller = controller;
            }
            adopt(&mut r, choice).map_err(|e| e.to_string())?;
            if r.verification.adopted != s.verification.adopted || r.controller != s.controller {
                return Err(
                    "verification.adopted or the adopted controller differs when adopted again"
                        .into(),
                );
            }
        }
    }
    if s.simulation.result.is_some() {
        simulate(&mut r).map_err(|e| e.to_string())?;
        if r.simulation.result != s.simulation.result {
            return Err("simulation.result differs when the closed loop is run again".into());
        }
    }
    Ok(())
}

/// The session's controller through the robust qualification's runs on the plant process
/// `command` and, with `cases` (a [`crate::sim::qualify::select_cases`] selector: `all` or a
/// list), on each plant case, beside the session's finger (`external::qualify_on_plants`);
/// the one implementation behind `softpid simulate --qualify` and the app's Verify step.
/// The figures are stored finite. `done(k, n, case)` as each plant finishes.
pub fn qualify_on_plant(
    s: &Session,
    command: &str,
    opts: &crate::external::ExternalOptions,
    cases: Option<&str>,
    done: &(dyn Fn(usize, usize, &str) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<crate::external::check::PlantCheck, StepError> {
    use crate::sim::qualify::{qualification_set, select_cases};
    let f = failed("qualification on the plant");
    let c = s.controller.result.as_ref().ok_or(StepError::Missing {
        step: "qualification on the plant",
        missing: "a tuned controller",
    })?;
    let pid = Pid::new(c.pid.clone()).map_err(|e| f(e.to_string()))?;
    let twin = finger_setup(s);
    let cases = match cases {
        None => Vec::new(),
        Some(sel) => select_cases(&qualification_set(&twin), sel)
            .map_err(|e| f(format!("cases `{sel}`: {e}")))?,
    };
    let cmd = crate::external::PlantCommand::parse(command).map_err(&f)?;
    let mut rows =
        crate::external::check::qualify_on_plants(&cmd, opts, &twin, &pid, &cases, done, cancelled);
    if cancelled() {
        return Err(f("cancelled".into()));
    }
    for r in &mut rows {
        for p in [&mut r.plant, &mut r.twin].into_iter().flatten() {
            finite::sanitise_metrics(&mut p.thesis);
        }
    }
    let controller = s
        .verification
        .adopted
        .as_ref()
        .map_or("the Tune step's controller".to_string(), |a| a.name.clone());
    Ok(crate::external::check::PlantCheck {
        controller,
        config: c.pid.clone(),
        command: cmd.line,
        rows,
    })
}

/// Take the input range an external plant declared while recording `d` (its
/// `meta.input_range`): when it differs from the finger's, the tighter one becomes the
/// session's ([`super::FingerStep::take_plant_range`]) and the controller settings follow it.
/// Returns the range in words when it changed anything.
pub fn take_plant_range(s: &mut Session, d: &Dataset) -> Option<String> {
    let declared = d.meta.input_range?;
    let plant = d.meta.plant.clone().unwrap_or_else(|| "the plant".into());
    let name = plant.split(" (").next().unwrap_or(&plant).to_string();
    let before = s.finger.definition.input_range();
    s.finger.take_plant_range(&name, declared);
    let after = s.finger.definition.input_range();
    if before == after && s.finger.range_source.is_finger() {
        return None;
    }
    s.controller.settings = s.controller.settings.clone().honouring(after);
    Some(s.finger.range_words())
}

/// The experiment `design` played on the plant process `command` (the Finger step's external
/// plant, docs/architecture.md §3.11): started for the design's sample time (safe input: the
/// warm-up level), reset to its initial state, every sample a bounded round trip, closed with
/// its safe input. The one implementation behind the app's Experiment job on an external plant
/// and `softpid run --plant`. The outer error: the plant could not start; the inner result is
/// the run's (a plant that fails, or a cancel, keeps the rows recorded so far in
/// `RunError::Plant { partial }`).
pub fn experiment_on_plant(
    design: &PrbsDesign,
    command: &str,
    opts: &crate::external::ExternalOptions,
    cancelled: &dyn Fn() -> bool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Result<Dataset, crate::experiment::RunError>, crate::external::ExternalError> {
    let cmd = crate::external::PlantCommand::parse(command).map_err(|reason| {
        crate::external::ExternalError::Spawn {
            command: command.to_string(),
            reason,
        }
    })?;
    let mut plant =
        crate::external::ProcessPlant::start_for(&cmd, opts, design.ts, design.warmup_level)?;
    plant.reset(None)?;
    let name = plant.name().to_string();
    let mut guarded = crate::external::Cancellable {
        plant: &mut plant,
        cancelled,
    };
    let run =
        crate::experiment::run_design_with_progress(&mut guarded, design, Some(&name), progress);
    plant.close();
    Ok(run)
}

/// The calibration experiment ([`crate::sim::calibrate::calibration_input`], PRBS seed `seed`)
/// played on the plant process `command` at the operating input `u0` within its declared
/// input range (tightened by `range` when given), from a fresh start; the one implementation
/// behind `softpid calibrate --plant` and the calibration of `softpid run --plant`. The outer
/// error: the plant could not start; the inner result is the run's (a failing plant keeps the
/// rows recorded so far).
pub fn calibration_on_plant(
    command: &str,
    opts: &crate::external::ExternalOptions,
    range: Option<(f64, f64)>,
    u0: f64,
    seed: u64,
) -> Result<Result<Dataset, StepError>, crate::external::ExternalError> {
    let cmd = crate::external::PlantCommand::parse(command).map_err(|reason| {
        crate::external::ExternalError::Spawn {
            command: command.to_string(),
            reason,
        }
    })?;
    let ts = crate::experiment::PrbsDesign::default().ts;
    let mut plant = crate::external::ProcessPlant::start_for(&cmd, opts, ts, u0)?;
    let declared = (plant.hello().input.min, plant.hello().input.max);
    let range = crate::plant::FingerDef::tighter_range(range, declared);
    let input = match crate::sim::calibrate::calibration_input(range, u0, ts, seed) {
        Ok(i) => i,
        Err(e) => {
            plant.close();
            return Ok(Err(failed("calibration")(e.to_string())));
        }
    };
    plant.reset(None)?;
    let name = plant.name().to_string();
    let meta = crate::experiment::DatasetMeta {
        source: "calibration experiment".to_string(),
        finger: Some(name),
        seed: Some(seed),
        design: Some(format!(
            "staircase {}, then a fast PRBS about u₀ = {u0} (hold 0.02 s, seed {seed})",
            crate::sim::reach::range_text(range)
        )),
        ..crate::experiment::DatasetMeta::default()
    };
    let run = crate::experiment::play(&mut plant, &input.u, ts, input.warmup, meta, &mut |_, _| {});
    plant.close();
    Ok(run.map_err(|e| failed("calibration")(e.to_string())))
}

/// Calibrate the session's finger to `data` ([`crate::sim::calibrate::calibrate`]) and adopt
/// the result as the session's twin: the definition becomes the calibrated one, the nominal
/// definition is kept (`finger.nominal`), and the record says from which data, with the
/// held-out fit on `held_out` when given. The controller's settings keep the range.
pub fn calibrate_finger(
    s: &mut Session,
    data: &[Dataset],
    held_out: Option<&Dataset>,
    provenance: &str,
) -> Result<(), StepError> {
    let f = failed("calibration");
    let nominal = s
        .finger
        .nominal
        .clone()
        .unwrap_or_else(|| s.finger.definition.clone());
    let opts = crate::sim::calibrate::CalibrationOptions {
        settings: s.finger.sim.clone(),
        ..crate::sim::calibrate::CalibrationOptions::default()
    };
    let result =
        crate::sim::calibrate::calibrate(&nominal, data, &opts).map_err(|e| f(e.to_string()))?;
    let held_out_fit = match held_out {
        Some(d) => Some(
            crate::sim::calibrate::held_out_fit(&result.definition, &s.finger.sim, d)
                .map_err(|e| f(e.to_string()))?,
        ),
        None => None,
    };
    s.finger.definition = result.definition.clone();
    s.finger.nominal = Some(nominal);
    s.finger.calibration = Some(super::CalibrationRecord {
        data: provenance.to_string(),
        result,
        held_out_fit,
    });
    Ok(())
}
