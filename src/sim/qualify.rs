//! Robust qualification: one controller on the nominal finger and on a set of plant cases
//! (finger variations and operating points), with the checks a controller must pass on each.
//!
//! **Runs per plant** (ΔR in cm, t in s, r₀ the plant's rest ΔR at its operating input u₀;
//! each run starts at rest with a bumpless controller):
//! 1. *thesis*: the thesis ramp (0.1 cm/s, flips every 5 s, 30 s) from r₀, a 10 s hold, a
//!    +0.25 cm step for 10 s ([`Scenario::thesis`]): ramp RMSE after the first flip, hunting
//!    in the hold, the step from the rest;
//! 2. *contact and step down*: r₀ held for 10 s with a tip-force step at t = 1 s (a contact
//!    sized to move the finger [`TIP_FORCE_OPEN_LOOP_CM`] = 0.1 cm open-loop, pushing it
//!    open, and staying on), then a −0.25 cm step for 10 s. The contact is recovered when,
//!    from [`RECOVERY_TIME`] = 2 s after it on to the end of the hold, the error averaged over
//!    0.25 s (so measurement noise cannot fail it) stays within [`RECOVERY_BAND`] = 0.005 cm;
//! 3. *step from the top*: the ramp's first rise (5 s, to r₀ + 0.5 cm), a 5 s hold, a
//!    +0.25 cm step for 10 s.
//!
//! **Steps laid inside the reach** ([`StepPlan`], docs/architecture.md §3.12): on a finger
//! with an input range each step is checked against the reachable band of its twin
//! ([`super::reach`]) before any run: one that would leave it is laid toward the reachable
//! side (the step from the ramp's top goes down when up is out of reach), and one that fits
//! neither way is reported as beyond the actuator range and not run — not a failure of the
//! controller. The plan is made once, on the twin, so the plant process and its twin run the
//! same steps.
//!
//! A plant **passes** when all three ran stably, none saturated on its reference, the thesis hold holds still (2A of its
//! dominant line ≤ [`super::QUALIFY_2A`], [`super::metrics`]), all three steps are survived
//! ([`super::metrics`]) and the contact is recovered.
//!
//! **Plant cases** ([`qualification_set`], in this order): a 10 g tip mass, joint friction
//! ×0.5 and ×2, stiffness ×0.85 and ×1.15, measurement noise 0.002 cm with seeds 1 and 2 (at the nominal u₀),
//! and the nominal finger at two other operating inputs: u₀ ∓ 7.5 (20 and 35 on a finger without
//! a range), each moved inside the operating inputs whose thesis ramp stays in the reachable
//! band and left out when that brings it within 2.5 of u₀ (on the SoMo finger's 0–40 the ramp
//! from u₀ > 27.9 leaves the band, so only u₀ = 20 remains). The controller is the one designed on the
//! nominal finger (its feed-forward map included): the cases test it, they do not re-tune it.
//!
//! **Worst case** ([`worst_case_rmse`]): the largest ramp RMSE after the first flip over the
//! nominal finger and the noise-free cases; the noise cases are checked but do not rank (their
//! RMSE carries the noise's own 0.002 cm for every controller alike).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::SimError;
use super::evaluate::FingerSetup;
use super::metrics::{RunMetrics, StepCheck};
use super::reach::{Band, Laid, lay_step};
use super::reference::{Reference, Scenario};
use super::runner::{Trace, run_loop};
use crate::control::Pid;
use crate::plant::chain::Chain;

/// Open-loop ΔR change of the contact (cm).
pub const TIP_FORCE_OPEN_LOOP_CM: f64 = 0.1;
/// Time after the contact by which the error must be back in the band (s).
pub const RECOVERY_TIME: f64 = 2.0;
/// Band around the reference the contact must be recovered into (cm).
pub const RECOVERY_BAND: f64 = 0.005;
/// Averaging window of the recovery check (s).
pub const RECOVERY_AVERAGE: f64 = 0.25;
/// Time of the contact in the contact run (s).
const CONTACT_AT: f64 = 1.0;

/// Rise of the thesis ramp above its start, cm (0.1 cm/s for 5 s).
pub const THESIS_RAMP_RISE: f64 = 0.5;

/// Height of the qualification's steps, cm.
pub const STEP_HEIGHT: f64 = 0.25;

/// The steps of the three runs, laid inside the reachable band of the twin (see the module
/// header): each as asked, flipped, or beyond the range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepPlan {
    /// The +0.25 cm step from the rest after the thesis hold.
    pub thesis: Laid,
    /// The −0.25 cm step from the rest after the contact.
    pub down: Laid,
    /// The +0.25 cm step from the ramp's top.
    pub top: Laid,
    /// Why a step is not as asked, one sentence each (empty: all as asked).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl StepPlan {
    /// Every step as asked (a finger without an input range).
    pub fn as_asked() -> Self {
        Self {
            thesis: Laid::Kept {
                height: STEP_HEIGHT,
            },
            down: Laid::Kept {
                height: -STEP_HEIGHT,
            },
            top: Laid::Kept {
                height: STEP_HEIGHT,
            },
            notes: Vec::new(),
        }
    }

    /// The plan on `setup`'s finger at its u₀: the steps laid inside its band.
    pub fn of(setup: &FingerSetup) -> Result<Self, SimError> {
        match setup.band()? {
            None => Ok(Self::as_asked()),
            Some(band) => Self::in_band(&band, &setup.static_map()?, setup.rest_delta_r()?),
        }
    }

    /// The plan in `band` on `map`, from the rest ΔR `r0` (cm).
    pub fn in_band(
        band: &Band,
        map: &super::reach::StaticMap<'_>,
        r0: f64,
    ) -> Result<Self, SimError> {
        let thesis = lay_step(band, map, r0, STEP_HEIGHT)?;
        let down = lay_step(band, map, r0, -STEP_HEIGHT)?;
        let top = lay_step(band, map, r0 + THESIS_RAMP_RISE, STEP_HEIGHT)?;
        let notes = [
            (thesis, "from the rest after the hold"),
            (down, "from the rest after the contact"),
            (top, "from the ramp's top"),
        ]
        .iter()
        .filter_map(|(l, what)| l.note(what, band))
        .collect();
        Ok(Self {
            thesis,
            down,
            top,
            notes,
        })
    }

    /// The thesis scenario from `r0` with this plan's step (no step check when it is beyond
    /// the range).
    pub fn thesis_scenario(&self, r0: f64) -> Scenario {
        Scenario {
            step: self.thesis.height(),
            ..Scenario::thesis(r0)
        }
    }
}

/// A step's name in the verdicts: "+0.25 cm step from the rest" (with a true minus sign).
pub fn step_name(height: f64, from: &str) -> String {
    format!("{} cm step {from}", super::reach::signed(height))
}

/// One plant of the qualification set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantCase {
    /// Shown name, e.g. `friction ×0.5` or `u₀ = 20`.
    pub name: String,
    /// `(key, TOML value)` overrides of the finger definition.
    pub overrides: Vec<(String, String)>,
    /// Operating input, `None` = the nominal one.
    pub u0: Option<f64>,
    /// The case adds measurement noise (checked, not ranked).
    pub noisy: bool,
}

impl PlantCase {
    /// The nominal plant itself, as a case (no overrides, the nominal u₀).
    pub fn nominal() -> Self {
        Self {
            name: "nominal".into(),
            overrides: Vec::new(),
            u0: None,
            noisy: false,
        }
    }

    /// The case's name as a command-line word: lower case, `₀` → `0`, without `×`, `=` and
    /// `,`, words joined by `-` (`friction-0.5`, `noise-0.002-cm-seed-1`, `u0-20`).
    pub fn slug(&self) -> String {
        let plain: String = self
            .name
            .to_lowercase()
            .chars()
            .filter_map(|c| match c {
                '₀' => Some('0'),
                '×' | '=' | ',' => None,
                c => Some(c),
            })
            .collect();
        plain.split_whitespace().collect::<Vec<_>>().join("-")
    }
}

/// The cases of `set` a selector picks: `all`, or a comma-separated list of words each
/// contained in a case's [`PlantCase::slug`] (`friction` picks both friction cases); an
/// unknown word is refused, naming the cases.
pub fn select_cases(set: &[PlantCase], selector: &str) -> Result<Vec<PlantCase>, String> {
    if selector.trim() == "all" {
        return Ok(set.to_vec());
    }
    let mut picked = vec![false; set.len()];
    for word in selector.split(',').map(str::trim).filter(|w| !w.is_empty()) {
        let w = PlantCase {
            name: word.to_string(),
            ..PlantCase::nominal()
        }
        .slug();
        let mut any = false;
        for (i, c) in set.iter().enumerate() {
            if c.slug().contains(&w) {
                picked[i] = true;
                any = true;
            }
        }
        if !any {
            let names: Vec<String> = set.iter().map(PlantCase::slug).collect();
            return Err(format!(
                "no plant case matches `{word}`; the cases are all, {}",
                names.join(", ")
            ));
        }
    }
    if !picked.iter().any(|p| *p) {
        return Err("no plant case given: give all or a list such as friction-2,u0-20".into());
    }
    Ok(set
        .iter()
        .zip(picked)
        .filter(|(_, p)| *p)
        .map(|(c, _)| c.clone())
        .collect())
}

/// The qualification set of the module header for `setup`'s finger.
pub fn qualification_set(setup: &FingerSetup) -> Vec<PlantCase> {
    let n = setup.def.links.count;
    let list = |v: Vec<f64>, s: f64| super::sweep::scaled_list(&v, s);
    let fr = setup.def.joints.friction.expand(n);
    let k = setup.def.joints.stiffness.expand(n);
    let case = |name: String, o: Vec<(&str, String)>, noisy| PlantCase {
        name,
        overrides: o.into_iter().map(|(a, b)| (a.to_string(), b)).collect(),
        u0: None,
        noisy,
    };
    // The case most likely to fail first (the tip mass lowers the first mode the models
    // know), so that a failing controller stops early.
    let mut v = vec![case(
        "tip mass 10 g".into(),
        vec![("tip.mass", "0.01".into())],
        false,
    )];
    for s in [0.5, 2.0] {
        v.push(case(
            format!("friction ×{s}"),
            vec![("joints.friction", list(fr.clone(), s))],
            false,
        ));
    }
    for s in [0.85, 1.15] {
        v.push(case(
            format!("stiffness ×{s}"),
            vec![("joints.stiffness", list(k.clone(), s))],
            false,
        ));
    }
    for seed in [1, 2] {
        v.push(case(
            format!("noise 0.002 cm, seed {seed}"),
            vec![
                ("measurement.noise_std", "0.002".into()),
                ("measurement.noise_seed", format!("{seed}")),
            ],
            true,
        ));
    }
    for u0 in operating_inputs(setup) {
        v.push(PlantCase {
            name: format!("u₀ = {u0}"),
            overrides: Vec::new(),
            u0: Some(u0),
            noisy: false,
        });
    }
    v
}

/// The operating inputs of the qualification set's last two cases (see the module header).
pub fn operating_inputs(setup: &FingerSetup) -> Vec<f64> {
    const SPREAD: f64 = 7.5;
    const MIN_APART: f64 = 2.5;
    let u0 = setup.u0;
    let feasible = || -> Result<Option<(f64, f64)>, SimError> {
        let Some(band) = setup.band()? else {
            return Ok(None);
        };
        let map = setup.static_map()?;
        let lo = band.inputs().0;
        let hi = super::reach::input_for(&map, band.r_hi - THESIS_RAMP_RISE, band.range)?;
        Ok(Some((lo, hi.unwrap_or(lo))))
    };
    match feasible() {
        Ok(None) | Err(_) => vec![u0 - SPREAD, u0 + SPREAD],
        Ok(Some((lo, hi))) => {
            let low = ((u0 - SPREAD).max(lo) * 2.0).ceil() / 2.0;
            let high = ((u0 + SPREAD).min(hi) * 2.0).floor() / 2.0;
            [low, high]
                .into_iter()
                .filter(|u| (u - u0).abs() >= MIN_APART && *u >= lo && *u <= hi)
                .collect()
        }
    }
}

/// Recovery from the contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactCheck {
    /// The tip force applied (simulation units, vertical).
    pub force: f64,
    /// Largest |mean error over 0.25 s| from 2 s after the contact to the end of the hold, cm
    /// (`None`: the run stopped before).
    pub max_error_after: Option<f64>,
    /// Recovered: ran stably and `max_error_after` ≤ [`RECOVERY_BAND`].
    pub ok: bool,
}

/// The results of one plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantResult {
    /// The thesis run.
    pub thesis: RunMetrics,
    /// The −0.25 cm step from the rest (after the contact).
    pub step_down: Option<StepCheck>,
    /// The contact.
    pub contact: Option<ContactCheck>,
    /// The +0.25 cm step from the ramp's top.
    pub step_top: Option<StepCheck>,
    /// How the steps were laid inside the reachable band (`None`: as asked; results written
    /// before the actuator range existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan: Option<StepPlan>,
}

impl PlantResult {
    /// Every reason it fails, one short clause each (empty: it passes). A step beyond the
    /// actuator range did not run and is not a failure.
    pub fn failures(&self) -> Vec<String> {
        let plan = self.plan.clone().unwrap_or_else(StepPlan::as_asked);
        let name = |l: &Laid, from: &str, asked: f64| step_name(l.height().unwrap_or(asked), from);
        let mut r = self
            .thesis
            .failure_clauses(&name(&plan.thesis, "from the rest", STEP_HEIGHT));
        for (s, l, from, asked) in [
            (self.step_down, &plan.down, "from the rest", -STEP_HEIGHT),
            (self.step_top, &plan.top, "from the ramp's top", STEP_HEIGHT),
        ] {
            match (s, l.height()) {
                (_, None) => {}
                (Some(s), _) => r.extend(s.failure_clause(&name(l, from, asked))),
                (None, _) => r.push(format!("the {} did not run", name(l, from, asked))),
            }
        }
        match self.contact {
            Some(c) if c.ok => {}
            Some(ContactCheck {
                max_error_after: Some(e),
                ..
            }) => r.push(format!(
                "does not recover from the contact (|e| {e:.4} cm > {RECOVERY_BAND} cm 2 s after it)"
            )),
            Some(_) => r.push("diverges after the contact".into()),
            None => r.push("the contact run did not finish".into()),
        }
        r
    }

    /// Passes every check.
    pub fn passes(&self) -> bool {
        self.failures().is_empty()
    }
}

/// One case's result: the case, and its results or why it could not run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// The plant case.
    pub case: PlantCase,
    /// Its results, or why it could not run (an invalid override).
    pub result: Result<PlantResult, String>,
}

impl CaseResult {
    /// Ran and passes.
    pub fn passes(&self) -> bool {
        self.result.as_ref().is_ok_and(PlantResult::passes)
    }

    /// The ramp RMSE after the first flip (`None`: did not run).
    pub fn rmse(&self) -> Option<f64> {
        self.result
            .as_ref()
            .ok()
            .map(|r| r.thesis.after_first_flip.rmse)
    }

    /// The verdict clause: "passes" or the failures joined by "; ".
    pub fn verdict(&self) -> String {
        match &self.result {
            Ok(r) if r.passes() => "passes".into(),
            Ok(r) => r.failures().join("; "),
            Err(e) => format!("could not run: {e}"),
        }
    }
}

/// The vertical tip force that moves `setup`'s finger at rest at its u₀ by
/// −[`TIP_FORCE_OPEN_LOOP_CM`] (pushing it open): the static equilibria (frictionless) with
/// the force, solved for it by secant steps from the small-force slope to 10⁻⁶ cm.
pub fn contact_force(setup: &FingerSetup) -> Result<f64, SimError> {
    let mut chain = Chain::new(&setup.def)?;
    let base = chain.tip_force;
    let r0 = chain.delta_r(&chain.equilibrium(setup.u0)?);
    let mut moved = |f: f64| -> Result<f64, SimError> {
        chain.tip_force = [base[0], base[1] + f];
        Ok(chain.delta_r(&chain.equilibrium(setup.u0)?) - r0 + TIP_FORCE_OPEN_LOOP_CM)
    };
    let unresponsive = || {
        SimError::BadParameter(super::BadValue::new(
            "environment.tip_force",
            "the finger's rest bending does not respond to a tip force".to_string(),
        ))
    };
    let probe = 0.01;
    let (mut f0, mut g0) = (0.0, TIP_FORCE_OPEN_LOOP_CM);
    let slope = (moved(probe)? - g0) / probe;
    if !(slope.is_finite() && slope.abs() > 1e-12) {
        return Err(unresponsive());
    }
    let mut f1 = -g0 / slope;
    let mut g1 = moved(f1)?;
    for _ in 0..30 {
        if g1.abs() <= 1e-6 {
            return Ok(f1);
        }
        let d = g1 - g0;
        if !(d.is_finite() && d.abs() > 1e-15) {
            break;
        }
        let f2 = f1 - g1 * (f1 - f0) / d;
        (f0, g0) = (f1, g1);
        f1 = f2;
        g1 = moved(f1)?;
    }
    if g1.abs() <= 1e-3 {
        Ok(f1)
    } else {
        Err(unresponsive())
    }
}

/// Where a qualification's runs happen: the simulated finger ([`FingerSetup`]) or a plant
/// process (`crate::external::check`). Each run starts from the plant's rest at its operating
/// input with a bumpless controller.
pub trait QualifyPlant {
    /// Run `pid` on the scenario `at(r₀)`, r₀ the plant's rest ΔR (cm), from that rest; with
    /// `contact` = `(k, f)`, the vertical tip force grows by `f` from sample `k` on. Returns
    /// the trace and the scenario run.
    fn run_from_rest(
        &mut self,
        pid: &Pid,
        at: &dyn Fn(f64) -> Scenario,
        contact: Option<(usize, f64)>,
    ) -> Result<(Trace, Scenario), SimError>;

    /// The contact's added vertical tip force ([`contact_force`] of the finger, or of the
    /// simulated twin of a plant process).
    fn contact_force(&mut self) -> Result<f64, SimError>;

    /// The simulated finger this plant is checked beside (the finger itself, or the twin of a
    /// plant process): the steps are laid inside its reachable band ([`StepPlan::of`]).
    fn twin(&self) -> &FingerSetup;
}

impl QualifyPlant for FingerSetup {
    fn run_from_rest(
        &mut self,
        pid: &Pid,
        at: &dyn Fn(f64) -> Scenario,
        contact: Option<(usize, f64)>,
    ) -> Result<(Trace, Scenario), SimError> {
        let sc = at(self.rest_delta_r()?);
        sc.validate()?;
        let mut opts = self.loop_options(pid);
        if let Some((k, f)) = contact {
            opts.tip_force = Some((k, contact_tip_force(self, f)));
        }
        let trace = run_loop(
            self.at_rest()?,
            pid.clone(),
            sc.samples(pid.config().ts),
            opts,
        )?;
        Ok((trace, sc))
    }

    fn contact_force(&mut self) -> Result<f64, SimError> {
        contact_force(self)
    }

    fn twin(&self) -> &FingerSetup {
        self
    }
}

/// The total tip force during the contact: `setup`'s own (`environment.tip_force`) with the
/// vertical part grown by `added` (the contact's force).
pub fn contact_tip_force(setup: &FingerSetup, added: f64) -> [f64; 2] {
    let base = setup.def.environment.tip_force;
    [base[0], base[1] + added]
}

/// Run the three runs of the module header on `setup` (its finger at its u₀) with `pid`.
pub fn run_plant(setup: &FingerSetup, pid: &Pid) -> Result<PlantResult, SimError> {
    let thesis = setup.simulate(pid, &setup.thesis_scenario()?)?.metrics;
    complete(setup, pid, thesis)
}

/// Runs 2 and 3 of the module header on `setup`, given the thesis run's metrics (run 1).
pub fn complete(
    setup: &FingerSetup,
    pid: &Pid,
    thesis: RunMetrics,
) -> Result<PlantResult, SimError> {
    complete_on(&mut setup.clone(), pid, thesis)
}

/// The three runs of the module header on any [`QualifyPlant`].
pub fn run_plant_on(plant: &mut dyn QualifyPlant, pid: &Pid) -> Result<PlantResult, SimError> {
    let plan = StepPlan::of(plant.twin())?;
    let (trace, sc) = plant.run_from_rest(pid, &|r0| plan.thesis_scenario(r0), None)?;
    let thesis = super::metrics::run_metrics(&trace, &sc);
    complete_on(plant, pid, thesis)
}

/// Runs 2 and 3 of the module header on any [`QualifyPlant`], given run 1's metrics.
pub fn complete_on(
    plant: &mut dyn QualifyPlant,
    pid: &Pid,
    thesis: RunMetrics,
) -> Result<PlantResult, SimError> {
    let ts = pid.config().ts;
    let plan = StepPlan::of(plant.twin())?;
    // Contact, then the step down.
    let contact_sc = |r0| Scenario {
        main: Reference::Step {
            initial: r0,
            height: 0.0,
            at: 0.0,
            duration: CONTACT_AT,
        },
        hold: 10.0 - CONTACT_AT,
        step: plan.down.height(),
        step_duration: 10.0,
    };
    let force = plant.contact_force()?;
    let k_contact = (CONTACT_AT / ts).round() as usize;
    let (trace, sc) = plant.run_from_rest(pid, &contact_sc, Some((k_contact, force)))?;
    let cm = super::metrics::run_metrics(&trace, &sc);
    let contact = Some(contact_check(&trace, &sc, force, k_contact));
    let step_down = if cm.stable { cm.step } else { None };
    // The contact run's own reference must not saturate either.
    let contact = contact.map(|c| ContactCheck {
        ok: c.ok && !cm.saturates_on_reference(),
        ..c
    });
    // The step from the top of the first rise.
    let top_sc = |r0| Scenario {
        main: Reference::Ramp {
            start: r0,
            slope: 0.1,
            half_period: 5.0,
            duration: 5.0,
        },
        hold: 5.0,
        step: plan.top.height(),
        step_duration: 10.0,
    };
    let (trace, sc) = plant.run_from_rest(pid, &top_sc, None)?;
    let tm = super::metrics::run_metrics(&trace, &sc);
    let step_top = match tm.step {
        // Saturating on the first rise fails the step from the top as well.
        Some(s) if tm.saturates_on_reference() => Some(StepCheck { ok: false, ..s }),
        s if tm.stable => s,
        _ => None,
    };
    Ok(PlantResult {
        thesis,
        step_down,
        contact,
        step_top,
        plan: (plan != StepPlan::as_asked()).then_some(plan),
    })
}

/// The contact check on the contact run's trace.
fn contact_check(trace: &Trace, sc: &Scenario, force: f64, k_contact: usize) -> ContactCheck {
    let ts = trace.ts;
    let w = sc.windows(ts);
    let from = k_contact + (RECOVERY_TIME / ts).round() as usize;
    let to = w.hold.1;
    let n_avg = ((RECOVERY_AVERAGE / ts).round() as usize).max(1);
    let s = &trace.samples;
    if s.len() < to || from + n_avg > to {
        return ContactCheck {
            force,
            max_error_after: None,
            ok: false,
        };
    }
    let mut worst = 0.0_f64;
    let mut acc: f64 = s[from..from + n_avg].iter().map(|x| x.e).sum();
    worst = worst.max((acc / n_avg as f64).abs());
    for k in from + n_avg..to {
        acc += s[k].e - s[k - n_avg].e;
        worst = worst.max((acc / n_avg as f64).abs());
    }
    ContactCheck {
        force,
        max_error_after: Some(worst),
        ok: worst <= RECOVERY_BAND,
    }
}

/// `setup` changed by `case` (its overrides and operating input).
pub fn case_setup(setup: &FingerSetup, case: &PlantCase) -> Result<FingerSetup, SimError> {
    Ok(FingerSetup {
        u0: case.u0.unwrap_or(setup.u0),
        ..setup.with_overrides(&case.overrides)?
    })
}

/// Run `pid` on `cases` of `setup`, in chunks of two in parallel (in the order given), stopping
/// after the first chunk with a failing case, and (with `bound`) after the first chunk with a
/// noise-free case whose ramp RMSE reaches `bound` (its worst case cannot be below it); the
/// results of the cases run, in order. With `stop_at_failure` false and no bound every case
/// runs.
pub fn run_cases(
    setup: &FingerSetup,
    pid: &Pid,
    cases: &[PlantCase],
    stop_at_failure: bool,
    bound: Option<f64>,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<CaseResult>, SimError> {
    let mut out = Vec::with_capacity(cases.len());
    for chunk in cases.chunks(2) {
        if cancelled() {
            return Err(SimError::Cancelled);
        }
        let rows: Vec<CaseResult> = chunk
            .par_iter()
            .map(|c| CaseResult {
                case: c.clone(),
                result: case_setup(setup, c)
                    .and_then(|s| run_plant(&s, pid))
                    .map_err(|e| e.to_string()),
            })
            .collect();
        let failed = rows.iter().any(|r| !r.passes());
        let beaten = bound.is_some_and(|b| {
            rows.iter()
                .filter(|r| !r.case.noisy)
                .any(|r| r.rmse().is_some_and(|v| v >= b))
        });
        out.extend(rows);
        if (failed && stop_at_failure) || beaten {
            break;
        }
    }
    Ok(out)
}

/// The worst-case ramp RMSE of the module header: the nominal one and every noise-free case
/// that ran (cm).
pub fn worst_case_rmse(nominal: f64, cases: &[CaseResult]) -> f64 {
    cases
        .iter()
        .filter(|c| !c.case.noisy)
        .filter_map(CaseResult::rmse)
        .fold(nominal, f64::max)
}
