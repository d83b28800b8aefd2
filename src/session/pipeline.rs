//! Re-running a session's steps from its settings and seeds.
//!
//! Each function computes one step's result from the session's inputs with the core layers
//! (no I/O) and writes it back into the session; [`run_all`] runs every step in order. Since
//! every core step is deterministic for its inputs and seeds, running a step again on a
//! loaded session reproduces the stored result bit for bit — [`check_reproducible`] does
//! exactly that and names the first step that differs.

use thiserror::Error;

use super::{ControllerResult, DataSource, MarginsRecord, Session, TuningMethod, Ultimate};
use crate::control::analysis::LoopAnalysis;
use crate::control::optimise::{OptimiseOptions, optimise};
use crate::control::ultimate::ultimate_p_only;
use crate::control::{Gains, Pid, Tf, TuningRule};
use crate::experiment::run_design;
use crate::plant::Finger;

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

/// Run every step in order (experiment, tuning when a model is present).
pub fn run_all(s: &mut Session) -> Result<(), StepError> {
    run_experiment(s)?;
    if s.identification.model.is_some() {
        tune(s)?;
    }
    Ok(())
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
    if s.controller.result.is_some() {
        tune(&mut r).map_err(|e| e.to_string())?;
        if r.controller.result != s.controller.result {
            return Err("controller.result differs when the tuning is run again".into());
        }
    }
    Ok(())
}
