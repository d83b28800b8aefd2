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
    BaselineResult, ControllerResult, DataSource, MarginsRecord, RobustnessRow, Session,
    SimulationResult, TuningMethod, Ultimate, finite,
};
use crate::control::analysis::LoopAnalysis;
use crate::control::optimise::{OptimiseOptions, optimise};
use crate::control::ultimate::ultimate_p_only;
use crate::control::{Gains, Pid, Tf, TuningRule};
use crate::experiment::{Dataset, PrbsDesign, PrbsKind, run_design};
use crate::ident::Model;
use crate::ident::order_table::{Stat, TableSpec, order_table};
use crate::ident::{ArxSpec, FitOptions};
use crate::plant::Finger;
use crate::sim::candidates::baseline_config;
use crate::sim::sweep::{default_variations, sweep};
use crate::sim::{Evaluation, FingerSetup, Scenario};

/// The thesis ramp slope for the stored ramp error, cm/s (DESIGN.md §3).
pub const RAMP_SLOPE: f64 = 0.1;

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
            run_design(&mut finger, &design, Some(&s.finger.definition.name))
                .map_err(|e| f(e.to_string()))
        })
        .collect();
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

/// Identify: the order table over the settings' orders and trials, then the chosen order
/// (the user's, else the recommended one) refit on trial 0 by the exact likelihood. Stores
/// the table and the model.
pub fn identify(s: &mut Session) -> Result<(), StepError> {
    let f = failed("identification");
    let trials = trial_datasets(s)?;
    let set = &s.identification.settings;
    let (est, val) = split_rows(trials[0].len(), trials[0].warmup, set.estimation_fraction);
    let spec = TableSpec {
        structure: set.structure,
        orders: (set.min_order..=set.max_order).collect(),
        nc_mode: set.nc_mode,
        nk: set.nk,
        estimation: Some(est),
        validation: val,
        detrend: set.detrend,
        ..TableSpec::default()
    };
    let mut table = order_table(&spec, &trials, &|_| {}).map_err(|e| f(e.to_string()))?;
    let chosen = match set.order {
        Some(n) => n,
        None => table
            .recommended
            .as_ref()
            .map(|r| r.n)
            .ok_or_else(|| f("no order could be fitted".into()))?,
    };
    let exact = TableSpec {
        exact: true,
        tolerance: FitOptions::default().tolerance,
        ..spec.clone()
    };
    let mut model = exact
        .fit(chosen, table.nk, &trials[0])
        .map_err(|e| f(e.to_string()))?;
    sanitise_model(&mut model);
    for r in &mut table.rows {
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
    table.cells.clear();
    s.identification.order_table = Some(table);
    s.identification.model = Some(model);
    Ok(())
}

/// Tune the controller on the session's model with its settings; stores the result.
pub fn tune(s: &mut Session) -> Result<(), StepError> {
    let f = failed("tuning");
    let model = s.identification.model.as_ref().ok_or(StepError::Missing {
        step: "tuning",
        missing: "an identified model",
    })?;
    let plant = Tf::from_model(model).map_err(|e| f(e.to_string()))?;
    let ts = plant.ts();
    let set = &s.controller.settings;
    let up = ultimate_p_only(&plant, set.extra_integrator).map_err(|e| f(e.to_string()))?;
    let ultimate = up.map(|u| Ultimate {
        ku: u.ku,
        wu: u.wu,
        pu: u.pu,
    });
    let rule_gains = |r: TuningRule| -> Result<Gains, StepError> {
        let u = ultimate.ok_or_else(|| {
            f("the P-only loop has no finite ultimate gain; enter gains by hand".into())
        })?;
        let pu = u.pu.ok_or_else(|| {
            f("the ultimate point is at z = 1 (no period); enter gains by hand".into())
        })?;
        r.gains(u.ku, pu).map_err(|e| f(e.to_string()))
    };
    let template = Pid::new(set.pid_config(
        Gains {
            kp: 0.0,
            ki: 0.0,
            kd: 0.0,
        },
        ts,
    ))
    .map_err(|e| f(e.to_string()))?;
    let gains = match &set.method {
        TuningMethod::Manual { gains } => *gains,
        TuningMethod::Rule { rule } => rule_gains(*rule)?,
        TuningMethod::Optimise { ms_max } => {
            let zn = rule_gains(TuningRule::ZnPid)?;
            let ms = match ms_max {
                Some(m) => *m,
                None => {
                    let zl = template
                        .with_gains(zn)
                        .and_then(|p| p.tf())
                        .and_then(|c| c.series(&plant))
                        .map_err(|e| f(e.to_string()))?;
                    let an = LoopAnalysis::new(&zl).map_err(|e| f(e.to_string()))?;
                    match (an.stable, an.margins.ms) {
                        (true, Some(m)) => m,
                        _ => return Err(f("the Ziegler–Nichols loop is unstable, so it gives no Ms bound; set ms_max".into())),
                    }
                }
            };
            optimise(&template, &plant, zn, &OptimiseOptions::new(ms))
                .map_err(|e| f(e.to_string()))?
                .gains
        }
    };
    let pid = template.with_gains(gains).map_err(|e| f(e.to_string()))?;
    let l = pid
        .tf()
        .and_then(|c| c.series(&plant))
        .map_err(|e| f(e.to_string()))?;
    let an = LoopAnalysis::new(&l).map_err(|e| f(e.to_string()))?;
    let fin = |v: Option<f64>| v.filter(|x| x.is_finite());
    s.controller.result = Some(ControllerResult {
        ultimate,
        pid: pid.config().clone(),
        stable: an.stable,
        loop_type: an.constants.loop_type,
        ramp_ess: if an.stable {
            fin(an.constants.ramp_error(RAMP_SLOPE))
        } else {
            None
        },
        margins: MarginsRecord {
            gm: fin(an.margins.gm),
            wpc: fin(an.margins.wpc),
            pm: fin(an.margins.pm),
            wgc: fin(an.margins.wgc),
            ms: fin(an.margins.ms),
        },
        closed_loop_poles: an
            .poles
            .iter()
            .filter(|p| p.re.is_finite() && p.im.is_finite())
            .map(|p| [p.re, p.im])
            .collect(),
    });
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

/// The baseline ARX model of the session: ARX(na, nb) by least squares on the rows after the
/// warm-up of the session's dataset, detrended per the identification settings, with the
/// order table's delay (or the delay estimated from the data).
pub fn baseline_model(s: &Session, na: usize, nb: usize) -> Result<Model, StepError> {
    let f = failed("simulation");
    let ds = s.experiment.dataset.as_ref().ok_or(StepError::Missing {
        step: "simulation",
        missing: "a dataset (run the experiment)",
    })?;
    let nk = match (&s.identification.order_table, s.identification.settings.nk) {
        (_, Some(nk)) => nk,
        (Some(t), None) => t.nk,
        (None, None) => {
            crate::ident::delay::estimate_delay(ds, &crate::ident::delay::DelayOptions::default())
                .map_err(|e| f(e.to_string()))?
                .nk
        }
    };
    let mut m = ArxSpec { na, nb, nk }
        .fit_with(
            ds,
            &FitOptions {
                detrend: s.identification.settings.detrend,
                ..FitOptions::default()
            },
        )
        .map_err(|e| f(e.to_string()))?;
    sanitise_model(&mut m);
    Ok(m)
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
    let scenario = Scenario::thesis(rest);
    let controller = setup
        .simulate(&pid, &scenario)
        .map_err(|e| f(e.to_string()))?;
    finite_or("simulation", "controller", &controller)?;
    let baseline = match s.simulation.settings.baseline_arx {
        None => None,
        Some((na, nb)) => {
            let model = baseline_model(s, na, nb)?;
            let cfg = baseline_config(&model, &format!("ARX({na},{nb})"))
                .map_err(|e| f(e.to_string()))?;
            let bpid = Pid::new(cfg.clone()).map_err(|e| f(e.to_string()))?;
            let evaluation = setup
                .simulate(&bpid, &scenario)
                .map_err(|e| f(e.to_string()))?;
            finite_or("simulation", "baseline", &evaluation)?;
            Some(BaselineResult {
                model,
                pid: cfg,
                evaluation,
            })
        }
    };
    let robustness = if s.simulation.settings.robustness {
        let vars = default_variations(&setup);
        sweep(&setup, &pid, &scenario, &vars, &|_, _| {})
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
    });
    Ok(())
}

/// Run every step in order: experiment, identification, tuning, simulation.
pub fn run_all(s: &mut Session) -> Result<(), StepError> {
    run_experiment(s)?;
    identify(s)?;
    tune(s)?;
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
    if s.simulation.result.is_some() {
        simulate(&mut r).map_err(|e| e.to_string())?;
        if r.simulation.result != s.simulation.result {
            return Err("simulation.result differs when the closed loop is run again".into());
        }
    }
    Ok(())
}
