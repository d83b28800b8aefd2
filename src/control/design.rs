//! One controller design: plant model + controller settings → the designed controller and
//! everything the faces show about it. The CLI (`softpid tune`), the app's Tune step, the
//! session pipeline and the report all call these functions and never recompute a step.
//!
//! The chain (docs/architecture.md §3, PID and root locus):
//!
//! 1. the **ultimate point** (ku, ωu, Pu) of the P-only loop kp·G, or kp·Ts/(z−1)·G with the
//!    extra integrator, solved exactly on the unit circle ([`ultimate_p_only`]);
//! 2. the **gains**: a tuning rule on (ku, Pu) ([`rule_gains`]), the gains the user entered,
//!    or the ramp-RMSE optimiser started from Ziegler–Nichols subject to Ms ≤ the bound (the
//!    Ms of the Ziegler–Nichols loop when no bound is given), optionally robust over a set of
//!    models;
//! 3. the **loop analysis** of L(z) = C(z)·G(z) with C the full [`PidConfig`] (gains, the
//!    discretisation, extra integrator): closed-loop poles, stability, loop type, error
//!    constants, exact margins GM/PM/Ms, and the steady-state error to the thesis ramp
//!    (0.1 cm/s, cm) ([`analyse`]);
//! 4. the **model responses** of a stable loop: the unit-step response over 5 s and the
//!    thesis triangle ramp (0.1 cm/s, flips every 5 s, 30 s) with its RMSE in cm;
//! 5. the optimiser's **trade-off** curve: the best model ramp RMSE for Ms bounds from 1.3 up
//!    to the bound used ([`tradeoff_bounds`], [`crate::control::optimise::tradeoff`]).
//!
//! A design that cannot be made (no ultimate point to apply a rule to, an unstable
//! Ziegler–Nichols loop with no Ms bound, an invalid controller) is a typed [`DesignError`].

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::analysis::LoopAnalysis;
use super::optimise::{OptimiseOptions, OptimiseResult, optimise};
use super::response::{closed_loop_response, thesis_ramp, tracking_metrics};
use super::ultimate::ultimate_p_only;
use super::{AntiWindup, ControlError, Derivative, Gains, Integrator, Pid, PidConfig, Tf};
use super::{TuningRule, UltimatePoint};

/// Slope of the thesis ramp whose steady-state error is reported, cm/s.
pub const RAMP_SLOPE: f64 = 0.1;
/// Length of the model step response, s.
pub const STEP_SECONDS: f64 = 5.0;

/// How the controller gains are obtained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TuningMethod {
    /// A rule on the ultimate point (ku, Pu).
    Rule {
        /// The rule.
        rule: TuningRule,
    },
    /// The optimiser (ramp RMSE subject to an Ms bound).
    Optimise {
        /// Ms bound; `None`: the Ms of the Ziegler–Nichols gains.
        ms_max: Option<f64>,
    },
    /// Gains entered by the user (or adopted from the verified candidate table).
    Manual {
        /// The gains.
        gains: Gains,
    },
}

/// Controller settings: everything but the gains (which the tuning produces), with the
/// method that produces them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSettings {
    /// How the gains are obtained.
    pub method: TuningMethod,
    /// Extra integrator Ts/(z−1) (zero ramp error).
    pub extra_integrator: bool,
    /// Integrator discretisation.
    pub integrator: Integrator,
    /// Derivative discretisation.
    pub derivative: Derivative,
    /// Output limits (u_min, u_max) in actuation units.
    pub limits: Option<(f64, f64)>,
    /// Anti-windup scheme.
    pub anti_windup: AntiWindup,
    /// Integrator dead-band on |e| in cm (0 = off).
    pub dead_band: f64,
    /// Reference feed-forward (two-degree-of-freedom PID), `None` = off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feed_forward: Option<crate::control::FeedForward>,
    /// Back-calculation's tracking time follows the gains
    /// ([`PidConfig::default_tracking_time`], replacing the `tt` of `anti_windup`): how the
    /// settings of a finger with an input range start, before any gains exist.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tt_auto: bool,
    /// The output limits were removed on purpose although the finger has an input range
    /// (otherwise [`ControllerSettings::honouring`] limits the controller to it); the report
    /// states it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub unlimited: bool,
}

impl Default for ControllerSettings {
    /// The thesis controller: Ziegler–Nichols PID on the loop with the extra integrator,
    /// forward Euler integrator and derivative, no limits.
    fn default() -> Self {
        Self {
            method: TuningMethod::Rule {
                rule: TuningRule::ZnPid,
            },
            extra_integrator: true,
            integrator: Integrator::ForwardEuler,
            derivative: Derivative::Forward,
            limits: None,
            anti_windup: AntiWindup::None,
            dead_band: 0.0,
            feed_forward: None,
            tt_auto: false,
            unlimited: false,
        }
    }
}

impl ControllerSettings {
    /// The thesis controller ([`ControllerSettings::default`]) on an actuator with the input
    /// `range`: limited to it with back-calculation whose Tt follows the gains.
    pub fn for_range(range: Option<(f64, f64)>) -> Self {
        Self::default().honouring(range)
    }

    /// These settings on an actuator with the input `range` (docs/architecture.md §3.12):
    /// unchanged without a range or when the limits were removed on purpose
    /// ([`ControllerSettings::unlimited`]); otherwise the limits become the range (the tighter
    /// of the two where both are set) and an unlimited integrator gets back-calculation with
    /// the gains' tracking time.
    pub fn honouring(mut self, range: Option<(f64, f64)>) -> Self {
        let Some(range) = range else {
            return self;
        };
        if self.unlimited {
            return self;
        }
        self.limits = Some(crate::plant::FingerDef::tighter_range(self.limits, range));
        if self.anti_windup == AntiWindup::None {
            self.anti_windup = AntiWindup::BackCalculation { tt: 1.0 };
            self.tt_auto = true;
        }
        self
    }

    /// The full PID configuration with gains `g` at sample time `ts` (back-calculation's Tt
    /// from the gains with [`ControllerSettings::tt_auto`]).
    pub fn pid_config(&self, g: Gains, ts: f64) -> PidConfig {
        let mut cfg = self.concrete_config(g, ts);
        if self.tt_auto && matches!(cfg.anti_windup, AntiWindup::BackCalculation { .. }) {
            cfg.anti_windup = AntiWindup::BackCalculation {
                tt: cfg.default_tracking_time(),
            };
        }
        cfg
    }

    fn concrete_config(&self, g: Gains, ts: f64) -> PidConfig {
        PidConfig {
            kp: g.kp,
            ki: g.ki,
            kd: g.kd,
            ts,
            integrator: self.integrator,
            derivative: self.derivative,
            extra_integrator: self.extra_integrator,
            limits: self.limits,
            anti_windup: self.anti_windup,
            dead_band: self.dead_band,
            feed_forward: self.feed_forward.clone(),
        }
    }

    /// The settings that reproduce `cfg` exactly: its structure, and its gains as
    /// [`TuningMethod::Manual`] (how a candidate from the verification table is adopted).
    pub fn of_config(cfg: &PidConfig) -> Self {
        Self {
            method: TuningMethod::Manual {
                gains: Gains {
                    kp: cfg.kp,
                    ki: cfg.ki,
                    kd: cfg.kd,
                },
            },
            extra_integrator: cfg.extra_integrator,
            integrator: cfg.integrator,
            derivative: cfg.derivative,
            limits: cfg.limits,
            anti_windup: cfg.anti_windup,
            dead_band: cfg.dead_band,
            feed_forward: cfg.feed_forward.clone(),
            tt_auto: false,
            unlimited: false,
        }
    }
}

/// Why a design could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// A rule needs an ultimate point and the P-only loop never reaches the unit circle.
    #[error(
        "the P-only loop {p_loop} never reaches the unit circle, so there is no ultimate point to tune from; enter gains instead"
    )]
    NoUltimatePoint {
        /// The P-only loop, e.g. `kp·Ts/(z−1)·G`.
        p_loop: &'static str,
    },
    /// The ultimate crossing is at z = 1: no ultimate period for a rule.
    #[error(
        "the P-only loop {p_loop} crosses the unit circle at z = 1 (no ultimate period); enter gains instead"
    )]
    NoUltimatePeriod {
        /// The P-only loop.
        p_loop: &'static str,
    },
    /// The optimiser needs an Ms bound and the Ziegler–Nichols loop gives none.
    #[error("the Ziegler–Nichols loop is unstable, so it gives no Ms bound; set the Ms bound")]
    NoMsBound,
    /// The controller or the loop is invalid, or a numerical step failed.
    #[error("{0}")]
    Control(#[from] ControlError),
}

/// The model responses of a stable loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelResponses {
    /// Closed-loop unit-step response over [`STEP_SECONDS`], one value per sample.
    pub step: Vec<f64>,
    /// The thesis ramp reference, cm.
    pub ramp_r: Vec<f64>,
    /// The closed-loop response to it, cm.
    pub ramp_y: Vec<f64>,
    /// RMSE of the ramp response, cm.
    pub ramp_rmse: f64,
    /// max |r − y| over the ramp, cm.
    pub ramp_max_abs_error: f64,
}

/// The analysis of one controller on one model (steps 3–4 of the module header).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopDesign {
    /// The open loop L = C·G.
    pub open_loop: Tf,
    /// Poles, stability, error constants, margins.
    pub analysis: LoopAnalysis,
    /// Steady-state error to the thesis ramp, cm (`None`: unstable or unbounded).
    pub ramp_ess: Option<f64>,
    /// Model responses (`None`: the loop is unstable).
    pub responses: Option<ModelResponses>,
}

/// What the optimiser did (for [`TuningMethod::Optimise`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OptimiserOutcome {
    /// The Ms bound used.
    pub ms_max: f64,
    /// Its starting gains (Ziegler–Nichols).
    pub start: Gains,
    /// The result.
    pub result: OptimiseResult,
}

/// A designed controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The ultimate point of the P-only loop (`None`: it never reaches the unit circle).
    pub ultimate: Option<UltimatePoint>,
    /// The controller exactly as analysed and simulated.
    pub config: PidConfig,
    /// Its loop on the model.
    pub loop_design: LoopDesign,
    /// The optimiser's outcome when the method is [`TuningMethod::Optimise`].
    pub optimiser: Option<OptimiserOutcome>,
}

/// The P-only loop the ultimate point belongs to, as shown in messages.
pub fn p_only_loop(extra_integrator: bool) -> &'static str {
    if extra_integrator {
        "kp·Ts/(z−1)·G"
    } else {
        "kp·G"
    }
}

/// The gains of `rule` on the ultimate point `up` of the P-only loop (with the extra
/// integrator when `extra_integrator`, which only names the loop in the error).
pub fn rule_gains(
    up: Option<&UltimatePoint>,
    rule: TuningRule,
    extra_integrator: bool,
) -> Result<Gains, DesignError> {
    let p_loop = p_only_loop(extra_integrator);
    let u = up.ok_or(DesignError::NoUltimatePoint { p_loop })?;
    let pu = u.pu.ok_or(DesignError::NoUltimatePeriod { p_loop })?;
    Ok(rule.gains(u.ku, pu)?)
}

/// The gains of `rule` on `plant`'s own ultimate point (steps 1–2 for a rule).
pub fn rule_design(
    plant: &Tf,
    rule: TuningRule,
    extra_integrator: bool,
) -> Result<Gains, DesignError> {
    let up = ultimate_p_only(plant, extra_integrator)?;
    rule_gains(up.as_ref(), rule, extra_integrator)
}

/// Analyse `cfg` on `plant` (steps 3–4): loop, poles, margins, ramp error, and the model
/// responses when the loop is stable.
pub fn analyse(plant: &Tf, cfg: &PidConfig) -> Result<LoopDesign, DesignError> {
    let l = Pid::new(cfg.clone())?.tf()?.series(plant)?;
    let analysis = LoopAnalysis::new(&l)?;
    let ramp_ess = if analysis.stable {
        analysis
            .constants
            .ramp_error(RAMP_SLOPE)
            .filter(|v| v.is_finite())
    } else {
        None
    };
    let responses = if analysis.stable {
        let ts = plant.ts();
        let n_step = (STEP_SECONDS / ts).round() as usize + 1;
        let step = closed_loop_response(&l, &vec![1.0; n_step])?;
        let ramp_r = thesis_ramp(ts);
        let ramp_y = closed_loop_response(&l, &ramp_r)?;
        let tm = tracking_metrics(&ramp_r, &ramp_y);
        Some(ModelResponses {
            step,
            ramp_r,
            ramp_y,
            ramp_rmse: tm.rmse,
            ramp_max_abs_error: tm.max_abs_error,
        })
    } else {
        None
    };
    Ok(LoopDesign {
        open_loop: l,
        analysis,
        ramp_ess,
        responses,
    })
}

/// The Ms bounds of the trade-off curve: five from 1.3 up to `ms_max`.
pub fn tradeoff_bounds(ms_max: f64) -> Vec<f64> {
    (0..5)
        .map(|i| 1.3 + (ms_max - 1.3).max(0.0) * i as f64 / 4.0)
        .collect()
}

/// The optimiser step: ramp RMSE on `plant` subject to Ms ≤ `ms_max` (the Ms of the
/// Ziegler–Nichols loop when `None`), robust over `robust_set`, from the Ziegler–Nichols
/// gains of `template`'s structure.
pub fn optimised_gains(
    plant: &Tf,
    template: &Pid,
    up: Option<&UltimatePoint>,
    ms_max: Option<f64>,
    robust_set: &[Tf],
) -> Result<OptimiserOutcome, DesignError> {
    let extra = template.config().extra_integrator;
    let zn = rule_gains(up, TuningRule::ZnPid, extra)?;
    let ms_max = match ms_max {
        Some(m) => m,
        None => {
            let zl = analyse(plant, &template.with_gains(zn)?.config().clone())?;
            match (zl.analysis.stable, zl.analysis.margins.ms) {
                (true, Some(m)) => m,
                _ => return Err(DesignError::NoMsBound),
            }
        }
    };
    let opt = OptimiseOptions {
        robust_set: robust_set.to_vec(),
        ..OptimiseOptions::new(ms_max)
    };
    let result = optimise(template, plant, zn, &opt)?;
    Ok(OptimiserOutcome {
        ms_max,
        start: zn,
        result,
    })
}

/// Design the controller of `settings` on `plant` (the whole chain of the module header but
/// the trade-off curve), robust over `robust_set` when the method is the optimiser.
pub fn design(
    plant: &Tf,
    settings: &ControllerSettings,
    robust_set: &[Tf],
) -> Result<Design, DesignError> {
    let ts = plant.ts();
    let ultimate = ultimate_p_only(plant, settings.extra_integrator)?;
    let zero = Gains {
        kp: 0.0,
        ki: 0.0,
        kd: 0.0,
    };
    let template = Pid::new(settings.pid_config(zero, ts))?;
    let mut optimiser = None;
    let gains = match &settings.method {
        TuningMethod::Manual { gains } => *gains,
        TuningMethod::Rule { rule } => {
            rule_gains(ultimate.as_ref(), *rule, settings.extra_integrator)?
        }
        TuningMethod::Optimise { ms_max } => {
            let o = optimised_gains(plant, &template, ultimate.as_ref(), *ms_max, robust_set)?;
            let g = o.result.gains;
            optimiser = Some(o);
            g
        }
    };
    let config = settings.pid_config(gains, ts);
    let loop_design = analyse(plant, &config)?;
    Ok(Design {
        ultimate,
        config,
        loop_design,
        optimiser,
    })
}
