//! One controller, one scenario, one plant: the finger at rest at an operating input, or an
//! identified model as plant about the same operating point.
//!
//! The finger's static gain g (cm per input unit) at the operating input u₀ is the slope of
//! its static map, g = (ΔR(u₀ + 2.5) − ΔR(u₀ − 2.5))/5 from two rest equilibria (at u₀ = 27.5:
//! the PRBS levels 25 and 30). A type-1 loop with integral gain ki then tracks a ramp of slope v
//! with the error v/(ki·g) (its Kv is ki·g), which is how the baseline is checked on the finger.
//!
//! The plant preview ([`FingerSetup::plant_preview`], the Tune screen's "plant truth") is the
//! thesis ramp from the rest ΔR (30 s) and the 10 s hold, without the step check: 4001 samples
//! at ts = 10 ms, scored like the thesis scenario (ramp RMSE after the first flip in cm, hunting
//! in the hold).

use serde::{Deserialize, Serialize};

use super::metrics::{RunMetrics, run_metrics};
use super::reference::{Reference, Scenario};
use super::runner::{LoopOptions, Trace, run_loop};
use super::{ModelPlant, SimError};
use crate::control::{FeedForward, InverseMap, Pid};
use crate::ident::Model;
use crate::plant::chain::Chain;
use crate::plant::{Finger, FingerDef, SimSettings};

/// Nodes of the finger's tabulated inverse static map (1 input unit apart over 0–40).
pub const FF_NODES: usize = 41;

/// The operating input of the thesis (the PRBS warm-up level).
pub const DEFAULT_U0: f64 = 27.5;

/// Length of the plant preview's hold after the thesis ramp, s (the thesis scenario's hold).
pub const PREVIEW_HOLD: f64 = 10.0;

/// The plant preview's scenario from `rest_delta_r` (cm): the thesis ramp, a
/// [`PREVIEW_HOLD`] s hold at its last value, no step check.
pub fn preview_scenario(rest_delta_r: f64) -> Scenario {
    Scenario {
        main: Reference::thesis_ramp(rest_delta_r),
        hold: PREVIEW_HOLD,
        step: None,
        step_duration: 0.0,
    }
}

/// A trace and its metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The samples.
    pub trace: Trace,
    /// Their metrics.
    pub metrics: RunMetrics,
}

/// The finger, its integration settings and the operating input.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerSetup {
    /// The finger definition.
    pub def: FingerDef,
    /// Integration settings.
    pub settings: SimSettings,
    /// Operating input u₀.
    pub u0: f64,
}

impl FingerSetup {
    /// `def` with the default settings at u₀ = 27.5.
    pub fn new(def: FingerDef) -> Self {
        Self {
            def,
            settings: SimSettings::default(),
            u0: DEFAULT_U0,
        }
    }

    /// This setup with `FingerDef::set` overrides `(key, TOML value)` applied to its finger
    /// (a variation of it; the settings and u₀ kept).
    pub fn with_overrides(&self, overrides: &[(String, String)]) -> Result<Self, SimError> {
        let mut def = self.def.clone();
        for (k, v) in overrides {
            def.set(k, v)?;
        }
        Ok(Self {
            def,
            ..self.clone()
        })
    }

    /// The finger at rest at u₀.
    pub fn at_rest(&self) -> Result<Finger, SimError> {
        Ok(Finger::at_rest(&self.def, &self.settings, self.u0)?)
    }

    /// The rest ΔR at u₀ (cm), where the thesis ramp starts.
    pub fn rest_delta_r(&self) -> Result<f64, SimError> {
        Ok(self.at_rest()?.delta_r())
    }

    /// Static gain g = (ΔR(u₀ + 2.5) − ΔR(u₀ − 2.5))/5 in cm per input unit.
    pub fn static_gain(&self) -> Result<f64, SimError> {
        let at = |u| Finger::at_rest(&self.def, &self.settings, u).map(|f| f.delta_r());
        Ok((at(self.u0 + 2.5)? - at(self.u0 - 2.5)?) / 5.0)
    }

    /// The reference feed-forward of this finger ([`crate::control::feedforward`]): the
    /// inverse of its static map ΔR*(u) (frictionless rest equilibria, cm) over
    /// [`FingerDef::map_range`] at [`FF_NODES`] nodes, the Coulomb term u_c = mean joint
    /// friction bound / actuation gain (input units), the default rate limit.
    pub fn feed_forward(&self) -> Result<FeedForward, SimError> {
        let chain = Chain::new(&self.def)?;
        let (lo, hi) = self.def.map_range();
        let map = InverseMap::from_map(lo, hi, FF_NODES, |u| {
            chain.equilibrium(u).map(|q| chain.delta_r(&q))
        })?;
        let n = self.def.links.count;
        let fr = self.def.joints.friction.expand(n);
        let gain = self.def.actuation.gain.abs();
        let coulomb = if gain > 0.0 {
            fr.iter().sum::<f64>() / n as f64 / gain
        } else {
            0.0
        };
        let ff = FeedForward {
            map,
            coulomb,
            rate_limit: crate::control::feedforward::DEFAULT_RATE_LIMIT,
        };
        ff.validate()?;
        Ok(ff)
    }

    /// The thesis scenario from the rest ΔR, its step laid inside the reachable band
    /// ([`super::qualify::StepPlan`]).
    pub fn thesis_scenario(&self) -> Result<Scenario, SimError> {
        let plan = super::qualify::StepPlan::of(self)?;
        Ok(plan.thesis_scenario(self.rest_delta_r()?))
    }

    /// The finger's static map u ↦ ΔR (cm): the frictionless rest equilibrium at the constant
    /// input u, at any u (also beyond the actuator range; [`super::reach`]).
    pub fn static_map(&self) -> Result<impl Fn(f64) -> Result<f64, SimError> + use<>, SimError> {
        let chain = Chain::new(&self.def)?;
        Ok(move |u: f64| Ok(chain.delta_r(&chain.equilibrium(u)?)))
    }

    /// The reachable ΔR band of the finger's input range ([`super::reach::band`] with
    /// [`super::reach::RANGE_MARGIN`]); `None` for a finger without a range.
    pub fn band(&self) -> Result<Option<super::reach::Band>, SimError> {
        match self.def.input_range() {
            None => Ok(None),
            Some(range) => Ok(Some(super::reach::band(
                range,
                super::reach::RANGE_MARGIN,
                &self.static_map()?,
            )?)),
        }
    }

    /// `scenario` with its step check laid inside the reachable band from the main
    /// reference's last value ([`super::reach::lay_step`]), and why it was laid, when it was.
    pub fn lay_checks(&self, scenario: &Scenario) -> Result<(Scenario, Option<String>), SimError> {
        let (Some(h), Some(band)) = (scenario.step, self.band()?) else {
            return Ok((scenario.clone(), None));
        };
        let last = scenario.main.value(scenario.main.duration());
        let laid = super::reach::lay_step(&band, &self.static_map()?, last, h)?;
        let note = laid.note("after the hold", &band);
        Ok((
            Scenario {
                step: laid.height(),
                ..scenario.clone()
            },
            note,
        ))
    }

    /// Check that `scenario`'s main reference stays in the reachable band (`what` names it in
    /// the refusal); `Ok(Ok(()))` also for a finger without a range.
    pub fn check_reach(
        &self,
        scenario: &Scenario,
        what: &str,
    ) -> Result<Result<(), super::reach::Unreachable>, SimError> {
        let Some(band) = self.band()? else {
            return Ok(Ok(()));
        };
        let r0 = self.rest_delta_r()?;
        let r = scenario.main.samples(0.01);
        let (lo, hi) = r
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        if !(lo.is_finite() && hi.is_finite()) {
            return Ok(Ok(()));
        }
        super::reach::check_span(&band, &self.static_map()?, what, r0, (lo - r0, hi - r0))
    }

    /// Loop options: the PID's limits flag saturation, else the actuator's input range.
    pub fn loop_options(&self, pid: &Pid) -> LoopOptions {
        let mut o = LoopOptions::new(pid.config().ts, self.u0, pid);
        if o.saturation.is_none() {
            o.saturation = self.def.input_range();
        }
        o
    }

    /// Run `scenario` on the finger at rest at u₀ with `pid` (bumpless start).
    pub fn simulate(&self, pid: &Pid, scenario: &Scenario) -> Result<Evaluation, SimError> {
        scenario.validate()?;
        let ts = pid.config().ts;
        let trace = run_loop(
            self.at_rest()?,
            pid.clone(),
            scenario.samples(ts),
            self.loop_options(pid),
        )?;
        let metrics = run_metrics(&trace, scenario);
        Ok(Evaluation { trace, metrics })
    }

    /// [`FingerSetup::simulate`] that stops at the next sample once `cancelled` says so
    /// ([`SimError::Cancelled`]).
    pub fn simulate_until(
        &self,
        pid: &Pid,
        scenario: &Scenario,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Evaluation, SimError> {
        scenario.validate()?;
        let ts = pid.config().ts;
        let mut finger = self.at_rest()?;
        let plant = crate::plant::Cancellable {
            plant: &mut finger,
            cancelled,
        };
        let trace = run_loop(
            plant,
            pid.clone(),
            scenario.samples(ts),
            self.loop_options(pid),
        )?;
        if cancelled() {
            return Err(SimError::Cancelled);
        }
        let metrics = run_metrics(&trace, scenario);
        Ok(Evaluation { trace, metrics })
    }

    /// The plant preview of `pid`: [`FingerSetup::simulate`] of [`preview_scenario`] from the
    /// rest ΔR at u₀ (the thesis ramp and the hold, no step), so its ramp RMSE after the first
    /// flip (cm) and its hold check are those of the plant verification's runs.
    pub fn plant_preview(&self, pid: &Pid) -> Result<Evaluation, SimError> {
        self.simulate(pid, &preview_scenario(self.rest_delta_r()?))
    }
}

/// Run `scenario` with `pid` on `model` as plant about (u0, y0), without innovations.
pub fn simulate_model(
    model: &Model,
    u0: f64,
    y0: f64,
    pid: &Pid,
    scenario: &Scenario,
) -> Result<Evaluation, SimError> {
    scenario.validate()?;
    let plant = ModelPlant::new(model, u0, y0)?;
    let ts = model.ts;
    let mut opts = LoopOptions::new(ts, u0, pid);
    opts.saturation = pid.config().limits;
    let trace = run_loop(plant, pid.clone(), scenario.samples(ts), opts)?;
    let metrics = run_metrics(&trace, scenario);
    Ok(Evaluation { trace, metrics })
}
