//! Candidate controllers, run on the plant, and the choice among them.
//!
//! Designs (all in the parallel form of docs/architecture.md §3, ts of the model):
//! * **ZN PID + extra integrator** (the thesis workflow) on each model: ultimate point (ku, Pu)
//!   of the P-only loop kp·Ts/(z−1)·G, then kp = 0.6ku, ki = 1.2ku/Pu, kd = 0.075ku·Pu, forward
//!   Euler integrator and derivative, C(z)·Ts/(z−1) (type-2 loop).
//! * **optimised**: the ramp-RMSE optimiser of [`crate::control::optimise`] from the ZN gains on
//!   the recommended model, Ms ≤ the ZN loop's Ms.
//! * **robust**: the same with the neighbour models as constraints (stable, same Ms bound).
//! * **baseline**: ZN PI on the ARX model (kp = 0.45ku, ki = 0.54ku/Pu, no extra integrator,
//!   type 1; ramp error slope/Kv = slope/(ki·G(1))).
//! * **Tyreus–Luyben PID + extra integrator** on each model (kp = ku/2.2, Ti = 2.2 Pu,
//!   Td = Pu/6.3): less integral action than ZN, hence less wind-up against the friction.
//! * **stiffened** copies of the rule designs: all gains × K with K = min(2, k_max/1.25), k_max
//!   the upper end of the model loop's stable gain-factor interval containing 1 (a 25 % gain
//!   reserve on the model), made when K > 1.05. A stiffer loop shrinks the band in which the
//!   finger sticks during the ramp, which is where most of its ramp error on the plant comes
//!   from (the model does not know the friction).
//! * **robust PI / PID** (type 1) on the recommended model: MIGO ([`crate::control::migo`]),
//!   the largest ki with Ms ≤ [`MS_MAX`] = 1.6 (PI) or each of [`ROBUST_MS`] (PID) on the
//!   recommended model *and* its order-table neighbours (so no identified model calls them
//!   unstable), forward-Euler integrator, backward derivative;
//! * the same with the finger's **reference feed-forward** (two-degree-of-freedom PID,
//!   [`crate::control::feedforward`]): u = m⁻¹(r) + u_c·sign(ṙ) + C·e, so the integrator no
//!   longer supplies the ramp nor climbs through the friction band at each flip, and the
//!   gentle robust feedback only corrects the residual; the most robust one (Ms 1.2) also
//!   detuned, all gains ×0.5 and ×0.25 ([`DETUNE`]);
//! * each rule design again with the integrator dead-bands [`DEAD_BANDS`] (the integrators stop
//!   while |e| < dead-band: once the finger sticks close enough to the reference, nothing
//!   winds up against the friction, which is what breaks the stick–slip limit cycle).
//!
//! Every candidate is limited to the finger's input range with back-calculation anti-windup
//! ([`PidConfig::limited_to`], docs/architecture.md §3.12): what is verified is what ships.
//!
//! Verification ([`verify`]): every candidate (plus, when given, the user's own controller
//! from Tune, judged by the same rules) on the finger and on its design model, with a
//! [`Verdict`] in words per candidate, and the recommendation — one value the session
//! stores and every face (CLI, TUI, GUI, report) shows.
//!
//! Qualification, in stages so the run stays fast:
//! 1. every candidate on the nominal finger (thesis scenario) and on its design model: its
//!    loop on the design model and on the recommended model (the one the session's Tune step
//!    analyses once a candidate is adopted) is stable, it ran stably on the finger, holds still
//!    in the hold (2A ≤ 0.005 cm, [`super::metrics`]) and survives the step;
//! 2. the survivors, in order of their nominal ramp RMSE, through the robust qualification
//!    ([`super::qualify`]): the contact and the two further steps on the nominal finger, then
//!    every plant case of [`super::qualify::qualification_set`] (stopping at the first failing
//!    pair of cases). A survivor whose nominal RMSE is already at or above the best worst case
//!    found so far cannot win (its worst case is at least its nominal RMSE) and is not run on
//!    the cases, and one whose RMSE on a case reaches it stops there; the table says so (such
//!    a row does not qualify: it was not run on every case).
//!
//! Choice ([`recommend`]): nothing when the thesis ramp leaves the actuator's reachable band
//! ([`Verification::reach`]: a row can then only "pass" by lagging behind the ramp); else,
//! among the candidates that pass both stages, the lowest worst-case
//! ramp RMSE ([`super::qualify::worst_case_rmse`]: after the first flip, over the nominal
//! finger and every noise-free case; ties: the earlier candidate). None qualifies → no
//! recommendation (the table still shows all). A loop that is unstable on its model but held
//! together by the finger's friction is flagged, not chosen.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::evaluate::{Evaluation, FingerSetup};
use super::metrics::RunMetrics;
use super::qualify::{
    CaseResult, PlantResult, complete, qualification_set, run_cases, worst_case_rmse,
};
use super::reference::Scenario;
use super::{CandidateError, SimError};
use crate::control::design::rule_design;
use crate::control::margins::max_sensitivity;
use crate::control::migo::{MS_MAX, migo};
use crate::control::optimise::{OptimiseOptions, optimise};
use crate::control::{FeedForward, Gains, Pid, PidConfig, Tf, TuningRule};
use crate::experiment::{Dataset, PrbsDesign, run_design};
use crate::ident::{ArxSpec, FitOptions, Model};
use crate::plant::Finger;

/// Integrator dead-bands of the dead-band variants, cm. Whether a dead-band ends the
/// stick–slip limit cycle is a matter of where the slipping finger next sticks (inside the
/// band: the integrators stop and it stays; outside: they wind up again), so no single value
/// works for every design; a wider band also costs ramp tracking (the error rides at about the
/// band's edge). On the SoMo finger with the thesis models, each of 0.001–0.004 cm ends the
/// hunting of some designs but not of others, at a ramp RMSE of 0.017–0.03 cm; which one
/// qualifies is decided on the plant, never assumed.
pub const DEAD_BANDS: [f64; 2] = [0.001, 0.002];

/// The Ms bounds of the robust type-1 designs: the usual 1.6, and 1.4 and 1.2 for plants that
/// differ more from the identified models than the order table's neighbours do (a heavier or
/// softer finger moves the lightly damped first mode).
pub const ROBUST_MS: [f64; 3] = [MS_MAX, 1.4, 1.2];

/// Gain factors of the detuned copies of the most robust PID with feed-forward (1 = as
/// designed).
pub const DETUNE: [f64; 3] = [1.0, 0.5, 0.25];

/// A model with the name shown in the table (e.g. `ARMAX(2)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedModel {
    /// Shown name.
    pub name: String,
    /// The model.
    pub model: Model,
}

/// The models the candidates are designed on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateModels {
    /// The order table's recommendation.
    pub recommended: NamedModel,
    /// Its neighbours in the order table (n − 1, n + 1).
    pub neighbours: Vec<NamedModel>,
    /// The ARX model for the baseline.
    pub baseline: Option<NamedModel>,
}

impl CandidateModels {
    /// The transfer functions of the recommended model and its neighbours: the set the
    /// robust designs must hold on (a model that has none is left out).
    pub fn design_set(&self) -> Vec<Tf> {
        std::iter::once(&self.recommended)
            .chain(self.neighbours.iter())
            .filter_map(|m| Tf::from_model(&m.model).ok())
            .collect()
    }

    /// The model called `name` (recommended, a neighbour or the baseline).
    pub fn find(&self, name: &str) -> Option<&Model> {
        std::iter::once(&self.recommended)
            .chain(self.neighbours.iter())
            .chain(self.baseline.iter())
            .find(|m| m.name == name)
            .map(|m| &m.model)
    }
}

/// A controller to try.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Shown name, e.g. `ZN PID+I ARMAX(2)`.
    pub name: String,
    /// The model it was designed on.
    pub model: String,
    /// The controller.
    pub config: PidConfig,
    /// True for the ARX + ZN-PI baseline (or its dead-band variant).
    pub baseline: bool,
}

/// A candidate's results on the plant and on its design model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateResult {
    /// The candidate.
    pub candidate: Candidate,
    /// On the finger.
    pub metrics: RunMetrics,
    /// On its design model as plant (noise-free), `None` if that could not run.
    pub model_metrics: Option<RunMetrics>,
    /// The closed loop C·G on the design model is stable (Schur–Cohn); `None` if unknown.
    pub model_loop_stable: Option<bool>,
    /// The closed loop on the recommended (session's) model is stable — the loop the Tune
    /// step analyses once the candidate is adopted; `None` if unknown.
    #[serde(default)]
    pub session_model_stable: Option<bool>,
    /// Stage 2, the robust qualification (`None`: not reached, it failed stage 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustResult>,
}

/// A candidate's robust qualification (stage 2 of the module header).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustResult {
    /// The nominal finger with the contact and the two further steps (`None`: not run).
    pub nominal: Option<PlantResult>,
    /// The plant cases run, in the order of the qualification set.
    pub cases: Vec<CaseResult>,
    /// Size of the qualification set.
    pub n_cases: usize,
    /// Why the cases were not run, when they were not.
    pub not_run: Option<String>,
    /// The worst-case ramp RMSE over the nominal finger and the noise-free cases run, cm.
    pub worst_rmse: f64,
}

impl RobustResult {
    /// The nominal checks and every case of the set ran and passed.
    pub fn passes(&self) -> bool {
        self.nominal.as_ref().is_some_and(PlantResult::passes)
            && self.cases.len() == self.n_cases
            && self.cases.iter().all(CaseResult::passes)
    }
}

impl CandidateResult {
    /// Stage 1: stable on its design model and on the recommended model, ran stably on the
    /// nominal finger, holds still in the hold and survives the step.
    pub fn passes_nominal(&self) -> bool {
        self.model_loop_stable != Some(false)
            && self.session_model_stable != Some(false)
            && self.metrics.stable
            && !self.metrics.saturates_on_reference()
            && self.metrics.holds_still()
            && self.metrics.step_ok()
    }

    /// Both stages passed (see the module header).
    pub fn qualifies(&self) -> bool {
        self.passes_nominal() && self.robust.as_ref().is_some_and(RobustResult::passes)
    }

    /// Passed every check it ran, but stage 2 stopped short because it cannot beat the best
    /// worst case (its nominal RMSE, or a case's, already reaches it): not counted as
    /// qualifying, though nothing failed.
    pub fn outranked(&self) -> bool {
        self.passes_nominal()
            && self.robust.as_ref().is_some_and(|r| {
                r.not_run.is_some()
                    && r.nominal.as_ref().is_none_or(PlantResult::passes)
                    && r.cases.len() < r.n_cases
                    && r.cases.iter().all(CaseResult::passes)
            })
    }

    /// The worst-case ramp RMSE as a table cell (cm, 4 decimals), "—" when the candidate
    /// was not run on the plant cases.
    pub fn worst_cell(&self) -> String {
        match &self.robust {
            Some(r) if !r.cases.is_empty() => format!("{:.4}", r.worst_rmse),
            _ => "—".to_string(),
        }
    }

    /// The robust qualification in one line: the worst case and each plant case's ramp RMSE
    /// (cm) or FAIL, or why the cases were not run; `None` before stage 2.
    pub fn robust_summary(&self) -> Option<String> {
        let r = self.robust.as_ref()?;
        if r.cases.is_empty() {
            return Some(format!(
                "plant cases: {}",
                r.not_run.as_deref().unwrap_or("not run")
            ));
        }
        let cells: Vec<String> = r
            .cases
            .iter()
            .map(|x| match (x.passes(), x.rmse()) {
                (true, Some(v)) => format!("{} {v:.4}", x.case.name),
                _ => format!("{} FAIL", x.case.name),
            })
            .collect();
        Some(format!(
            "worst case {:.4} cm over {} of {} plant cases: {}",
            r.worst_rmse,
            r.cases.len(),
            r.n_cases,
            cells.join(" · ")
        ))
    }

    /// The worst-case ramp RMSE when stage 2 ran, else the nominal one (cm).
    pub fn worst_rmse(&self) -> f64 {
        self.robust
            .as_ref()
            .map_or(self.metrics.after_first_flip.rmse, |r| r.worst_rmse)
    }
}

fn design_err(model: &str, source: crate::control::design::DesignError) -> SimError {
    SimError::Design(CandidateError::Design {
        model: model.to_string(),
        source,
    })
}

/// The ZN PID gains of the thesis workflow (P-only loop with the extra integrator).
pub fn zn_pid_extra(model: &Model, name: &str) -> Result<Gains, SimError> {
    rule_extra(model, name, TuningRule::ZnPid)
}

/// Gains of `rule` on the augmented plant (P-only loop kp·Ts/(z−1)·G), as the thesis tunes.
pub fn rule_extra(model: &Model, name: &str, rule: TuningRule) -> Result<Gains, SimError> {
    rule_design(&Tf::from_model(model)?, rule, true).map_err(|e| design_err(name, e))
}

/// Whether the loop of `cfg` on `model` is stable (Schur–Cohn on 1 + C·G).
pub fn model_loop_stable(cfg: &PidConfig, model: &Model) -> Result<bool, SimError> {
    let l = Pid::new(cfg.clone())?
        .tf()?
        .series(&Tf::from_model(model)?)?;
    Ok(crate::poly::roots::is_schur_stable(&(l.den() + l.num())))
}

/// The stiffening factor K = min(2, k_max/1.25) of the module header, `None` when K ≤ 1.05
/// or the design is not stable on its model.
pub fn stiffening_factor(cfg: &PidConfig, model: &Model) -> Result<Option<f64>, SimError> {
    let l = Pid::new(cfg.clone())?
        .tf()?
        .series(&Tf::from_model(model)?)?;
    let iv = crate::control::LocusProblem::of_loop(&l).stable_intervals()?;
    let Some(hi) = iv
        .iter()
        .find(|v| v.lo < 1.0 && v.hi.is_none_or(|h| h > 1.0))
        .map(|v| v.hi.unwrap_or(f64::INFINITY))
    else {
        return Ok(None);
    };
    let k = (hi / 1.25).min(2.0);
    Ok((k > 1.05).then_some(k))
}

/// The ZN PI gains of the baseline (P-only loop kp·G).
pub fn zn_pi(model: &Model, name: &str) -> Result<Gains, SimError> {
    rule_design(&Tf::from_model(model)?, TuningRule::ZnPi, false).map_err(|e| design_err(name, e))
}

/// The baseline controller: ZN PI on the ARX model, forward-Euler integrator, type 1.
pub fn baseline_config(arx: &Model, name: &str) -> Result<PidConfig, SimError> {
    let g = zn_pi(arx, name)?;
    Ok(PidConfig::new(g.kp, g.ki, 0.0, arx.ts))
}

/// The baseline's ARX(na, nb) model (`arx`) of `data`: least squares on the rows after the
/// warm-up, detrended when `detrend`, with delay `nk` or the delay estimated from the data
/// when `None`. The one baseline fit of softpid: `run`, sessions and `simulate` call it.
pub fn fit_baseline(
    data: &Dataset,
    arx: (usize, usize),
    nk: Option<usize>,
    detrend: bool,
) -> Result<NamedModel, SimError> {
    let ident = |e: crate::ident::IdentError| SimError::Design(CandidateError::Identification(e));
    let nk = match nk {
        Some(nk) => nk,
        None => {
            crate::ident::delay::estimate_delay(data, &crate::ident::delay::DelayOptions::default())
                .map_err(ident)?
                .nk
        }
    };
    let model = ArxSpec {
        na: arx.0,
        nb: arx.1,
        nk,
    }
    .fit_with(
        data,
        &FitOptions {
            detrend,
            ..FitOptions::default()
        },
    )
    .map_err(ident)?;
    Ok(NamedModel {
        name: format!("ARX({},{})", arx.0, arx.1),
        model,
    })
}

/// [`fit_baseline`] on a fresh run of `design` on `setup`'s finger.
pub fn baseline_from_finger(
    setup: &FingerSetup,
    design: &PrbsDesign,
    arx: (usize, usize),
    nk: Option<usize>,
    detrend: bool,
) -> Result<NamedModel, SimError> {
    let mut finger = Finger::new(&setup.def, &setup.settings)?;
    let data = run_design(&mut finger, design, Some(&setup.def.name))
        .map_err(|e| SimError::Design(CandidateError::Experiment(e)))?;
    fit_baseline(&data, arx, nk, detrend)
}

/// Ms of the thesis loop with `gains` on `model` (`None`: unstable or marginal).
fn ms_of(gains: Gains, model: &Model) -> Result<Option<f64>, SimError> {
    let pid = Pid::new(PidConfig::thesis(gains.kp, gains.ki, gains.kd, model.ts))?;
    let l = pid.tf()?.series(&Tf::from_model(model)?)?;
    let cl = l.den() + l.num();
    if !crate::poly::roots::is_schur_stable(&cl) {
        return Ok(None);
    }
    Ok(max_sensitivity(l.num(), l.den())?.map(|(m, _)| m))
}

/// Every candidate of the module header for `models`, the feed-forward ones with `ff`
/// (designs that fail are skipped and reported in the second vector as one sentence each).
pub fn default_candidates(
    models: &CandidateModels,
    ff: Option<&FeedForward>,
    range: Option<(f64, f64)>,
) -> (Vec<Candidate>, Vec<String>) {
    let mut out = Vec::new();
    let mut skipped = Vec::new();
    let mut push = |name: String, model: &str, config: PidConfig, baseline: bool| {
        for db in DEAD_BANDS {
            let mut c = config.clone();
            c.dead_band = db;
            out.push(Candidate {
                name: format!("{name} db {db}"),
                model: model.to_string(),
                config: c,
                baseline,
            });
        }
        out.insert(
            out.len() - DEAD_BANDS.len(),
            Candidate {
                name: name.clone(),
                model: model.to_string(),
                config,
                baseline,
            },
        );
    };
    let rec = &models.recommended;
    let mut all: Vec<&NamedModel> = vec![rec];
    all.extend(models.neighbours.iter());
    all.sort_by_key(|m| m.model.na());
    for m in &all {
        for (label, rule) in [("ZN", TuningRule::ZnPid), ("TL", TuningRule::TyreusLuyben)] {
            match rule_extra(&m.model, &m.name, rule) {
                Ok(g) => {
                    let cfg = PidConfig::thesis(g.kp, g.ki, g.kd, m.model.ts);
                    let stiff = stiffening_factor(&cfg, &m.model);
                    push(format!("{label} PID+I {}", m.name), &m.name, cfg, false);
                    match stiff {
                        Ok(Some(k)) => {
                            let g = g.scaled(k);
                            push(
                                format!("{label} PID+I {} ×{k:.2}", m.name),
                                &m.name,
                                PidConfig::thesis(g.kp, g.ki, g.kd, m.model.ts),
                                false,
                            );
                        }
                        Ok(None) => {}
                        Err(e) => skipped.push(format!("{label} PID+I {} stiffened: {e}", m.name)),
                    }
                }
                Err(e) => skipped.push(format!("{label} PID+I {}: {e}", m.name)),
            }
        }
    }
    // Optimised and robust designs on the recommended model.
    match zn_pid_extra(&rec.model, &rec.name).and_then(|zn| {
        let ms = ms_of(zn, &rec.model)?.ok_or_else(|| {
            SimError::Design(CandidateError::NoMsBound {
                model: rec.name.clone(),
            })
        })?;
        Ok((zn, ms))
    }) {
        Ok((zn, ms)) => {
            let ts = rec.model.ts;
            let template = Pid::new(PidConfig::thesis(0.0, 0.0, 0.0, ts));
            let g = Tf::from_model(&rec.model);
            match (template, g) {
                (Ok(template), Ok(g)) => {
                    let set: Vec<Tf> = models
                        .neighbours
                        .iter()
                        .filter_map(|m| Tf::from_model(&m.model).ok())
                        .collect();
                    let robust_opt = OptimiseOptions {
                        robust_set: set,
                        ..OptimiseOptions::new(ms)
                    };
                    // The two searches are independent and single-threaded: run them side by side.
                    let (plain, robust) = rayon::join(
                        || optimise(&template, &g, zn, &OptimiseOptions::new(ms)),
                        || {
                            (!robust_opt.robust_set.is_empty())
                                .then(|| optimise(&template, &g, zn, &robust_opt))
                        },
                    );
                    for (label, r) in [("optimised", Some(plain)), ("robust", robust)] {
                        match r {
                            Some(Ok(r)) => push(
                                format!("{label} {}", rec.name),
                                &rec.name,
                                PidConfig::thesis(r.gains.kp, r.gains.ki, r.gains.kd, ts),
                                false,
                            ),
                            Some(Err(e)) => skipped.push(format!("{label} {}: {e}", rec.name)),
                            None => {}
                        }
                    }
                }
                (Err(e), _) => skipped.push(format!("optimised {}: {e}", rec.name)),
                (_, Err(e)) => skipped.push(format!("optimised {}: {e}", rec.name)),
            }
        }
        Err(e) => skipped.push(format!("optimised {}: {e}", rec.name)),
    }
    // Robust type-1 designs (MIGO) on the recommended model and its neighbours.
    let set = models.design_set();
    let ts = rec.model.ts;
    let template = PidConfig::new(0.0, 0.0, 0.0, ts);
    let mut robust_rows = Vec::new();
    // PI at the usual bound (a tighter one only slows it further); PID at every bound.
    let specs: Vec<(&str, f64, bool)> = std::iter::once(("PI", MS_MAX, false))
        .chain(ROBUST_MS.iter().map(|&ms| ("PID", ms, true)))
        .collect();
    let designs: Vec<_> = specs
        .par_iter()
        .map(|&(_, ms, d)| migo(&template, &set, ms, d))
        .collect();
    for (&(label, ms, _), r) in specs.iter().zip(designs) {
        match r {
            Ok(g) => {
                let cfg = PidConfig::new(g.kp, g.ki, g.kd, ts);
                let name = format!("robust {label} Ms {ms} {}", rec.name);
                robust_rows.push(Candidate {
                    name: name.clone(),
                    model: rec.name.clone(),
                    config: cfg.clone(),
                    baseline: false,
                });
                if let Some(ff) = ff {
                    // The most robust PID is also offered detuned: with the feed-forward
                    // carrying the reference, a gentler feedback still tracks, and it keeps a
                    // margin on plants further from the identified models (a heavy tip on a
                    // short finger).
                    let scales: &[f64] = if label == "PID" && ms == ROBUST_MS[ROBUST_MS.len() - 1] {
                        &DETUNE
                    } else {
                        &[1.0]
                    };
                    for &k in scales {
                        let g = g.scaled(k);
                        robust_rows.push(Candidate {
                            name: if k == 1.0 {
                                format!("{name} + FF")
                            } else {
                                format!("{name} + FF ×{k}")
                            },
                            model: rec.name.clone(),
                            config: PidConfig {
                                feed_forward: Some(ff.clone()),
                                ..PidConfig::new(g.kp, g.ki, g.kd, ts)
                            },
                            baseline: false,
                        });
                    }
                }
            }
            Err(e) => skipped.push(format!("robust {label} Ms {ms} {}: {e}", rec.name)),
        }
    }
    if let Some(b) = &models.baseline {
        match baseline_config(&b.model, &b.name) {
            Ok(c) => push(format!("baseline ZN PI {}", b.name), &b.name, c, true),
            Err(e) => skipped.push(format!("baseline {}: {e}", b.name)),
        }
    }
    let pos = out.iter().position(|c| c.baseline).unwrap_or(out.len());
    out.splice(pos..pos, robust_rows);
    // Every design meets the actuator: limited to its range, with back-calculation.
    for c in &mut out {
        c.config = c.config.clone().limited_to(range);
    }
    (out, skipped)
}

/// Run every candidate on the finger (and on its design model) with `scenario`, in parallel,
/// results in the order of `candidates`; `progress(done, total)` per finished candidate.
pub fn evaluate_candidates(
    setup: &FingerSetup,
    models: &CandidateModels,
    candidates: &[Candidate],
    scenario: &Scenario,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<CandidateResult>, SimError> {
    evaluate_cancellable(setup, models, candidates, scenario, progress, &|| false)
}

/// [`evaluate_candidates`] that stops early (with [`SimError::Cancelled`]) once `cancelled`
/// returns true; candidates not yet started are not run.
pub fn evaluate_cancellable(
    setup: &FingerSetup,
    models: &CandidateModels,
    candidates: &[Candidate],
    scenario: &Scenario,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<CandidateResult>, SimError> {
    let y0 = setup.rest_delta_r()?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = candidates.len();
    candidates
        .par_iter()
        .map(|c| {
            if cancelled() {
                return Err(SimError::Cancelled);
            }
            let pid = Pid::new(c.config.clone())?;
            let on_finger: Evaluation = setup.simulate(&pid, scenario)?;
            let design_model = models.find(&c.model);
            let model_metrics = design_model.and_then(|m| {
                super::evaluate::simulate_model(m, setup.u0, y0, &pid, scenario)
                    .ok()
                    .map(|e| e.metrics)
            });
            let model_loop_stable = design_model.and_then(|m| model_loop_stable(&c.config, m).ok());
            let session_model_stable = if c.model == models.recommended.name {
                model_loop_stable
            } else {
                self::model_loop_stable(&c.config, &models.recommended.model).ok()
            };
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(d, total);
            Ok(CandidateResult {
                candidate: c.clone(),
                metrics: on_finger.metrics,
                model_metrics,
                model_loop_stable,
                session_model_stable,
                robust: None,
            })
        })
        .collect()
}

/// Stage 2 of the module header on `results` (after stage 1): the survivors in order of
/// their nominal ramp RMSE through the robust qualification on `setup`'s finger.
/// `progress(done, total)` per survivor.
pub fn qualify_robust(
    setup: &FingerSetup,
    results: &mut [CandidateResult],
    progress: &(dyn Fn(usize, usize) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<(), SimError> {
    let cases = qualification_set(setup);
    let mut order: Vec<usize> = (0..results.len())
        .filter(|&i| results[i].passes_nominal())
        .collect();
    order.sort_by(|&a, &b| {
        let ra = results[a].metrics.after_first_flip.rmse;
        let rb = results[b].metrics.after_first_flip.rmse;
        ra.total_cmp(&rb).then(a.cmp(&b))
    });
    let total = order.len();
    // Pairs in order: the nominal completions (contact, the two further steps) of a pair run
    // side by side, for the members the best worst case so far does not already rule out;
    // every decision depends on results only, never on timing.
    let mut best: Option<f64> = None;
    let mut done = 0;
    let nominal_rmses: Vec<f64> = results
        .iter()
        .map(|r| r.metrics.after_first_flip.rmse)
        .collect();
    let rmse = |i: usize| nominal_rmses[i];
    for pair in order.chunks(2) {
        if cancelled() {
            return Err(SimError::Cancelled);
        }
        let ruled_out = |i: usize, best: Option<f64>| best.is_some_and(|b| rmse(i) >= b);
        let completed: Vec<Option<Result<PlantResult, SimError>>> = pair
            .par_iter()
            .map(|&i| {
                (!ruled_out(i, best)).then(|| {
                    let r = &results[i];
                    complete(
                        setup,
                        &Pid::new(r.candidate.config.clone())?,
                        r.metrics.clone(),
                    )
                })
            })
            .collect();
        for (&i, nominal) in pair.iter().zip(completed) {
            let nominal = nominal.transpose()?;
            let nominal_rmse = rmse(i);
            let mut robust = RobustResult {
                nominal: None,
                cases: Vec::new(),
                n_cases: cases.len(),
                not_run: None,
                worst_rmse: nominal_rmse,
            };
            match (best, nominal) {
                (Some(b), nominal) if nominal_rmse >= b => {
                    robust.not_run = Some(format!(
                        "not run on the plant cases: its nominal ramp RMSE {nominal_rmse:.5} cm is already at or above the best worst case {b:.5} cm"
                    ));
                    robust.nominal = nominal;
                }
                (_, Some(nominal)) => {
                    if nominal.passes() {
                        let pid = Pid::new(results[i].candidate.config.clone())?;
                        robust.cases = run_cases(setup, &pid, &cases, true, best, cancelled)?;
                        robust.worst_rmse = worst_case_rmse(nominal_rmse, &robust.cases);
                        if let Some(b) = best
                            && robust.cases.len() < cases.len()
                            && robust.cases.iter().all(CaseResult::passes)
                        {
                            robust.not_run = Some(format!(
                                "the remaining plant cases not run: its worst case {:.5} cm already reaches the best worst case {b:.5} cm",
                                robust.worst_rmse
                            ));
                        }
                    } else {
                        robust.not_run = Some(
                            "not run on the plant cases: it fails on the nominal finger".into(),
                        );
                    }
                    robust.nominal = Some(nominal);
                    if robust.passes() {
                        best = Some(best.map_or(robust.worst_rmse, |b| b.min(robust.worst_rmse)));
                    }
                }
                // Ruled out before its completion by a best worst case that can only have
                // fallen since, so the first arm took it: unreachable.
                (_, None) => {}
            }
            results[i].robust = Some(robust);
            done += 1;
            progress(done, total);
        }
    }
    Ok(())
}

/// Name of the user's own controller in the verification table.
pub const USER_CANDIDATE: &str = "your Tune controller";

/// The candidate tournament on the plant: the models, every candidate with its results,
/// the recommendation, and the designs that could not be made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// The models the candidates were designed on.
    pub models: CandidateModels,
    /// Every candidate with its results on the finger (and on its design model), in the
    /// order they were generated; the user's controller, when given, is the last row.
    pub candidates: Vec<CandidateResult>,
    /// Index into `candidates` of the recommended one (`None`: none qualifies).
    pub recommended: Option<usize>,
    /// Designs that could not be made, one sentence each.
    pub skipped: Vec<String>,
    /// Rest ΔR at the operating input, cm.
    pub rest_delta_r: f64,
    /// The finger's static gain there, cm per input unit.
    pub static_gain: f64,
    /// The plant tuning of the recommended design, when asked for
    /// ([`super::plant_tune`]); its result is a row of `candidates`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant_tuning: Option<super::plant_tune::PlantTuned>,
    /// The finger's input range the candidates were limited to (`None`: unlimited).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<(f64, f64)>,
    /// The thesis ramp leaves the reachable band: why, with the input it needs and the
    /// operating input that centres it ([`super::reach::Unreachable`]); no candidate can
    /// then qualify.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach: Option<String>,
    /// How the qualification's steps and operating points were laid inside the reachable
    /// band, one sentence each ([`super::qualify::StepPlan`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub steps: Vec<String>,
}

/// Name prefix of the plant-tuned row.
pub const PLANT_TUNED: &str = "plant-tuned";

impl Verification {
    /// How many qualify, in words: "1 of 56 qualify on the finger and every plant case; 27
    /// more passed what they ran but cannot beat the best worst case" (their remaining plant
    /// cases were not run: [`CandidateResult::outranked`]).
    pub fn count_line(&self) -> String {
        if self.reach.is_some() {
            return format!(
                "none of {} can track the thesis ramp inside the actuator range (it leaves the reachable band): move the operating point",
                self.candidates.len()
            );
        }
        let q = self.candidates.iter().filter(|c| c.qualifies()).count();
        let o = self.candidates.iter().filter(|c| c.outranked()).count();
        let mut s = format!(
            "{q} of {} qualify on the finger and every plant case",
            self.candidates.len()
        );
        if o > 0 {
            s.push_str(&format!(
                "; {o} more passed what they ran but cannot beat the best worst case"
            ));
        }
        s
    }

    /// The recommended candidate, if one qualifies.
    pub fn recommended(&self) -> Option<&CandidateResult> {
        self.recommended.and_then(|i| self.candidates.get(i))
    }

    /// The thesis workflow's design (Ziegler–Nichols PID + extra integrator on the
    /// recommended model, no dead-band), the one a user compares against.
    pub fn thesis_zn(&self) -> Option<&CandidateResult> {
        let name = format!("ZN PID+I {}", self.models.recommended.name);
        self.candidates.iter().find(|c| c.candidate.name == name)
    }

    /// The plain ARX + ZN-PI baseline (no dead-band).
    pub fn baseline(&self) -> Option<&CandidateResult> {
        self.candidates
            .iter()
            .find(|c| c.candidate.baseline && c.candidate.config.dead_band == 0.0)
    }
}

/// Run the tournament: [`default_candidates`] on `models` plus `user` (the user's own
/// controller, designed on `models.recommended`) as the last row, each on the finger and on
/// its design model in `setup`'s thesis scenario, then [`recommend`]. With `tune_on_plant`,
/// the recommended design is then tuned on the plant ([`super::plant_tune`]) and the result,
/// `plant-tuned …`, qualified like every candidate (inserted before the user's row) and the
/// recommendation made again.
pub fn verify(
    setup: &FingerSetup,
    models: &CandidateModels,
    user: Option<&PidConfig>,
    tune_on_plant: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Verification, SimError> {
    let ff = setup.feed_forward();
    let range = setup.def.input_range();
    let (mut cands, mut skipped) = default_candidates(models, ff.as_ref().ok(), range);
    if let Err(e) = &ff {
        skipped.push(format!("the feed-forward designs: {e}"));
    }
    if let Some(cfg) = user {
        cands.push(Candidate {
            name: USER_CANDIDATE.to_string(),
            model: models.recommended.name.clone(),
            config: cfg.clone(),
            baseline: false,
        });
    }
    let scenario = setup.thesis_scenario()?;
    let what = format!(
        "the thesis ramp from u₀ = {}",
        super::reach::short(setup.u0)
    );
    let reach = setup
        .check_reach(&scenario, &what)?
        .err()
        .map(|u| u.to_string());
    let mut steps = super::qualify::StepPlan::of(setup)?.notes;
    if setup.band()?.is_some() {
        let ops = super::qualify::operating_inputs(setup);
        if ops.len() < 2 {
            steps.push(format!(
                "the plant cases have {} other operating point{} (u₀ = {}): the thesis ramp from the others leaves the reachable band",
                ops.len(),
                if ops.len() == 1 { "" } else { "s" },
                if ops.is_empty() {
                    "none".to_string()
                } else {
                    ops.iter().map(|u| super::reach::short(*u)).collect::<Vec<_>>().join(", ")
                }
            ));
        }
    }
    let n = cands.len();
    let stage1 = |d: usize, _t: usize| progress(d, 2 * n);
    let mut candidates =
        evaluate_cancellable(setup, models, &cands, &scenario, &stage1, cancelled)?;
    let stage2 = |d: usize, t: usize| progress(n + (d * n) / t.max(1), 2 * n);
    qualify_robust(setup, &mut candidates, &stage2, cancelled)?;
    // A thesis ramp beyond the actuator's reach cannot be tracked: a row that "passes" only
    // lags behind it without reaching the limit. Nothing is recommended (the adoption is then
    // NOT VERIFIED, naming the range and the operating point that centres the ramp).
    let reachable = reach.is_none();
    let mut recommended = recommend(&candidates).filter(|_| reachable);
    let mut plant_tuning = None;
    if tune_on_plant && let Some(i) = recommended {
        let start = candidates[i].candidate.clone();
        let tuned = super::plant_tune::tune_on_plant(setup, &start.config, &models.design_set())?;
        let cand = Candidate {
            name: format!("{PLANT_TUNED} {}", start.name),
            model: start.model.clone(),
            config: tuned.config.clone(),
            baseline: false,
        };
        let mut row =
            evaluate_cancellable(setup, models, &[cand], &scenario, &|_, _| {}, cancelled)?;
        qualify_robust(setup, &mut row, &|_, _| {}, cancelled)?;
        let at = if user.is_some() {
            candidates.len() - 1
        } else {
            candidates.len()
        };
        candidates.splice(at..at, row);
        recommended = recommend(&candidates).filter(|_| reachable);
        plant_tuning = Some(tuned);
    }
    Ok(Verification {
        models: models.clone(),
        candidates,
        recommended,
        skipped,
        rest_delta_r: setup.rest_delta_r()?,
        static_gain: setup.static_gain()?,
        plant_tuning,
        range,
        reach,
        steps,
    })
}

/// A candidate's verdict in words: whether it qualifies and every reason it does not.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// It qualifies (see [`CandidateResult::qualifies`]).
    pub qualifies: bool,
    /// One short clause per failed check ("hunts at 0.95 Hz, 0.088 cm peak-to-peak"),
    /// empty when it qualifies.
    pub reasons: Vec<String>,
}

impl Verdict {
    /// The verdict as one sentence fragment: "qualifies" or the reasons joined by "; ".
    pub fn text(&self) -> String {
        if self.qualifies {
            "qualifies".to_string()
        } else {
            self.reasons.join("; ")
        }
    }
}

impl CandidateResult {
    /// The verdict in words (the checks of [`CandidateResult::qualifies`], in that order).
    pub fn verdict(&self) -> Verdict {
        let m = &self.metrics;
        let mut reasons = Vec::new();
        if self.model_loop_stable == Some(false) {
            reasons.push(format!(
                "unstable on its design model {}",
                self.candidate.model
            ));
        }
        if self.session_model_stable == Some(false) && self.model_loop_stable != Some(false) {
            reasons.push("unstable on the recommended model (the loop Tune analyses)".to_string());
        }
        reasons.extend(m.failure_clauses("0.25 cm step"));
        if reasons.is_empty()
            && let Some(r) = &self.robust
        {
            if let Some(n) = &r.nominal {
                for f in n.failures() {
                    reasons.push(format!("{f} (nominal finger)"));
                }
            }
            for c in r.cases.iter().filter(|c| !c.passes()) {
                reasons.push(format!("on {}: {}", c.case.name, c.verdict()));
            }
            if reasons.is_empty()
                && let Some(why) = &r.not_run
            {
                reasons.push(why.clone());
            }
        }
        let qualifies = self.qualifies();
        if !qualifies && reasons.is_empty() {
            reasons.push("does not qualify".to_string());
        }
        Verdict { qualifies, reasons }
    }
}

/// The index of the recommended candidate (see the module header).
pub fn recommend(results: &[CandidateResult]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, r) in results.iter().enumerate() {
        if !r.qualifies() {
            continue;
        }
        let v = r.worst_rmse();
        if best.is_none_or(|(_, b)| v < b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}
