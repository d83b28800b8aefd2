//! The Tune step: the discrete PID on the chosen model — gains (parallel form, kp, ki in 1/s,
//! kd in s), the extra integrator Ts/(z−1) for zero ramp error, the derivative's
//! discretisation (filter N in rad/s), the nonlinear parts the simulation runs (integrator
//! dead-band on |e| in cm, output limits in actuation units, anti-windup with tracking time
//! Tt in s), a tuning rule applied to the ultimate point, the root locus of a chosen gain,
//! and the optimiser (model ramp RMSE in cm under an Ms bound).
//!
//! Every edit is validated (`PidConfig::validate`), analysed on the model ([`TuneView`],
//! synchronously: under 2 ms) and written into the session with how the gains were obtained
//! ([`GainSource`]); later steps become stale. The loop analysis is of the linear loop
//! C(z)·G(z): limits, anti-windup and the dead-band act only in the simulation. Beside it, the
//! plant preview runs the working controller on the nominal finger in the background (thesis
//! ramp and hold: ramp RMSE after the first flip in cm, hunting), see `preview`.

mod preview;
mod view;

use super::fields::{Bounds, Choice, FieldDef, FieldId, Number, names};
use super::{App, AppError, JobKind, JobOutput, Level, Step};
use crate::control::{AntiWindup, Derivative, Gains, LocusGain, PidConfig, Tf, TuningRule};
use crate::ident::Model;
use crate::session::{ControllerResult, TuningMethod};

pub use preview::{PlantPreview, PreviewOutput};
pub use view::{LOCUS_POINTS, LocusPoint, STEP_SECONDS, TuneView};

/// Labels of the Tune and Verify steps' fields that messages and tests quote.
pub mod labels {
    /// [`super::FieldId::FILTER_N`].
    pub const FILTER_N: &str = "filter N (rad/s)";
    /// [`super::FieldId::DEAD_BAND`].
    pub const DEAD_BAND: &str = "dead-band (cm)";
    /// [`super::FieldId::OUTPUT_LIMITS`].
    pub const OUTPUT_LIMITS: &str = "output limits";
    /// [`super::FieldId::U_MIN`].
    pub const U_MIN: &str = "u min";
    /// [`super::FieldId::U_MAX`].
    pub const U_MAX: &str = "u max";
    /// [`super::FieldId::ANTI_WINDUP_MODE`].
    pub const ANTI_WINDUP: &str = "anti-windup";
    /// [`super::FieldId::TRACKING_TIME`].
    pub const TRACKING_TIME: &str = "tracking time Tt (s)";
    /// [`crate::app::FieldId::RUN_VERIFICATION`].
    pub const RUN_VERIFICATION: &str = "[ Run verification on the finger ]";
    /// [`crate::app::FieldId::ADOPT_RECOMMENDED`].
    pub const ADOPT_RECOMMENDED: &str = "[ Adopt recommended ]";
}

/// Filter coefficient given to a derivative switched to filtered, rad/s.
pub const DEFAULT_FILTER_N: f64 = 100.0;
/// Output limits given when they are turned on and the finger defines no input range.
pub const DEFAULT_LIMITS: (f64, f64) = (0.0, 40.0);
/// Fine step of the dead-band, cm (the coarse step is 10×).
pub const DEAD_BAND_STEP: f64 = 0.0005;

/// How the working controller's gains were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainSource {
    /// A tuning rule on the ultimate point.
    Rule(TuningRule),
    /// The optimiser.
    Optimise,
    /// Typed, stepped, dragged on the root locus, or adopted from the verification table.
    Manual,
}

impl std::fmt::Display for GainSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            GainSource::Rule(r) => r.name(),
            GainSource::Optimise => "optimise",
            GainSource::Manual => "manual",
        })
    }
}

impl GainSource {
    /// The source the session's tuning method records.
    pub fn of_method(m: &TuningMethod) -> Self {
        match m {
            TuningMethod::Rule { rule } => GainSource::Rule(*rule),
            TuningMethod::Optimise { .. } => GainSource::Optimise,
            TuningMethod::Manual { .. } => GainSource::Manual,
        }
    }
}

/// Tune-step inputs.
#[derive(Debug, Clone)]
pub struct TuneSettings {
    /// The controller: gains, discretisation, extra integrator.
    pub cfg: PidConfig,
    /// Which gain the root locus varies.
    pub locus_gain: LocusGain,
    /// The rule offered.
    pub rule: TuningRule,
    /// Ms bound of the optimiser.
    pub ms_max: f64,
    /// How the gains were obtained.
    pub method: GainSource,
}

impl Default for TuneSettings {
    fn default() -> Self {
        Self {
            cfg: PidConfig::thesis(0.0, 0.0, 0.0, 0.01),
            locus_gain: LocusGain::Overall,
            rule: TuningRule::ZnPid,
            ms_max: 2.0,
            method: GainSource::Manual,
        }
    }
}

impl FieldId {
    /// Which gain the root locus varies.
    pub const LOCUS_GAIN: FieldId = FieldId::new("tune.locus_gain");
    /// Proportional gain.
    pub const KP: FieldId = FieldId::new("tune.kp");
    /// Integral gain.
    pub const KI: FieldId = FieldId::new("tune.ki");
    /// Derivative gain.
    pub const KD: FieldId = FieldId::new("tune.kd");
    /// Extra integrator Ts/(z−1).
    pub const EXTRA_INTEGRATOR: FieldId = FieldId::new("tune.extra_integrator");
    /// Derivative discretisation (forward / backward / filtered).
    pub const DERIVATIVE_FORM: FieldId = FieldId::new("tune.derivative");
    /// Filter coefficient N (rad/s) of the filtered derivative; "—" and not editable with
    /// the other derivatives.
    pub const FILTER_N: FieldId = FieldId::new("tune.filter_n");
    /// Integrator dead-band on |e|, cm (0 = off).
    pub const DEAD_BAND: FieldId = FieldId::new("tune.dead_band");
    /// Output limits on or off.
    pub const OUTPUT_LIMITS: FieldId = FieldId::new("tune.limits");
    /// Lower output limit (actuation units); "—" while the output is unlimited.
    pub const U_MIN: FieldId = FieldId::new("tune.u_min");
    /// Upper output limit (actuation units); "—" while the output is unlimited.
    pub const U_MAX: FieldId = FieldId::new("tune.u_max");
    /// Anti-windup scheme (none / clamping / back-calculation).
    pub const ANTI_WINDUP_MODE: FieldId = FieldId::new("tune.anti_windup");
    /// Tracking time Tt (s) of back-calculation; "—" with the other schemes.
    pub const TRACKING_TIME: FieldId = FieldId::new("tune.tracking_time");
    /// Tuning rule (Enter applies it).
    pub const RULE: FieldId = FieldId::new("tune.rule");
    /// Ms bound of the optimiser.
    pub const MS_MAX: FieldId = FieldId::new("tune.ms_max");
    /// Button: run the optimiser.
    pub const OPTIMISE: FieldId = FieldId::new("tune.optimise");
    /// Button: accept the controller.
    pub const ACCEPT_CONTROLLER: FieldId = FieldId::new("tune.accept");
}

fn has_model(a: &App) -> bool {
    a.session.identification.model.is_some()
}

/// New gains typed, stepped or dragged: the method becomes manual (restored when refused).
fn set_gains(app: &mut App, edit: impl FnOnce(&mut PidConfig)) -> Result<(), AppError> {
    let mut cfg = app.tune.cfg.clone();
    edit(&mut cfg);
    app.follow_tracking_time(&mut cfg);
    let before = std::mem::replace(&mut app.tune.method, GainSource::Manual);
    app.try_controller(cfg, false)
        .inspect_err(|_| app.tune.method = before)?;
    // The status line follows the gains (a rule's line would otherwise stay after a hand edit).
    let c = &app.tune.cfg;
    let text = format!("manual: kp {:.4}, ki {:.4}, kd {:.5}", c.kp, c.ki, c.kd);
    app.say(Level::Info, text);
    Ok(())
}

/// One of the nonlinear parts (filter N, dead-band, limits, anti-windup, Tt) changed: the
/// gains and their method are kept; the status line says where it acts.
fn set_structure(
    app: &mut App,
    id: FieldId,
    edit: impl FnOnce(&mut PidConfig),
) -> Result<(), AppError> {
    let mut cfg = app.tune.cfg.clone();
    edit(&mut cfg);
    app.try_controller(cfg, false)?;
    if id == FieldId::FILTER_N {
        return Ok(());
    }
    let c = &app.tune.cfg;
    if matches!(id, FieldId::ANTI_WINDUP_MODE | FieldId::OUTPUT_LIMITS)
        && c.anti_windup != AntiWindup::None
        && c.limits.is_none()
    {
        app.say(
            Level::Warn,
            "anti-windup acts only while the output is limited: turn output limits on",
        );
    } else if let Some(def) = super::fields::field_def(id) {
        let row = def.row(app);
        app.say(
            Level::Info,
            format!(
                "{} = {}: acts in the simulation (step 7); the loop analysis is of the linear loop",
                row.label, row.value
            ),
        );
    }
    Ok(())
}

fn filter_n_inactive(a: &App) -> Option<String> {
    (!matches!(a.tune.cfg.derivative, Derivative::Filtered { .. })).then(|| {
        format!(
            "{}: only the filtered derivative has a filter, so choose derivative = filtered first",
            labels::FILTER_N
        )
    })
}

fn limits_inactive(label: &str, a: &App) -> Option<String> {
    a.tune
        .cfg
        .limits
        .is_none()
        .then(|| format!("{label}: the output is unlimited, so turn output limits on first"))
}

fn tracking_time_inactive(a: &App) -> Option<String> {
    (!matches!(a.tune.cfg.anti_windup, AntiWindup::BackCalculation { .. })).then(|| {
        format!(
            "{}: only back-calculation has a tracking time, so choose anti-windup = back-calculation first",
            labels::TRACKING_TIME
        )
    })
}

/// A gain field (kp, ki, kd): manual gains, ±1 %/±10 % steps.
macro_rules! gain {
    ($id:expr, $label:expr, $gain:ident, $prec:expr) => {
        FieldDef::number(
            $id,
            $label,
            Number::new(
                |a| Some(a.tune.cfg.$gain),
                |a, v| set_gains(a, |c| c.$gain = v),
            )
            .relative(0.01)
            .prec($prec),
        )
        .visible_if(has_model)
    };
}

/// The Tune step's fields (none before a model exists).
pub(super) static FIELDS: &[FieldDef] = &[
    FieldDef::choice(
        FieldId::LOCUS_GAIN,
        "locus varies",
        Choice::new(
            |_| {
                LocusGain::ALL
                    .iter()
                    .map(|g| g.name().to_string())
                    .collect()
            },
            |a| {
                LocusGain::ALL
                    .iter()
                    .position(|g| *g == a.tune.locus_gain)
                    .unwrap_or(0)
            },
            |a, i| {
                a.tune.locus_gain = LocusGain::ALL[i % LocusGain::ALL.len()];
                a.refresh_tune(false);
                Ok(())
            },
        )
        .aliases(&[("overall", 0), ("k", 0)]),
    )
    .visible_if(has_model),
    gain!(FieldId::KP, "kp", kp, 4),
    gain!(FieldId::KI, "ki", ki, 4),
    gain!(FieldId::KD, "kd", kd, 5),
    FieldDef::toggle(
        FieldId::EXTRA_INTEGRATOR,
        "extra integrator",
        |a| a.tune.cfg.extra_integrator,
        |a, on| {
            let mut cfg = a.tune.cfg.clone();
            cfg.extra_integrator = on;
            // The forward derivative is proper only with the extra integrator.
            if !on && cfg.derivative == Derivative::Forward {
                cfg.derivative = Derivative::Backward;
            }
            a.try_controller(cfg, true)
        },
    )
    .visible_if(has_model),
    FieldDef::choice(
        FieldId::DERIVATIVE_FORM,
        "derivative",
        Choice::new(
            |_| names(&Derivative::KIND_NAMES),
            |a| a.tune.cfg.derivative.kind_index(),
            |a, i| {
                let mut cfg = a.tune.cfg.clone();
                // Already filtered: keep its N.
                let n = match cfg.derivative {
                    Derivative::Filtered { n } => n,
                    _ => DEFAULT_FILTER_N,
                };
                let name = Derivative::KIND_NAMES[i % Derivative::KIND_NAMES.len()];
                cfg.derivative = Derivative::from_kind_name(name, n).unwrap_or(cfg.derivative);
                a.try_controller(cfg, false)
            },
        ),
    )
    .visible_if(has_model),
    FieldDef::number(
        FieldId::FILTER_N,
        labels::FILTER_N,
        Number::new(
            |a| match a.tune.cfg.derivative {
                Derivative::Filtered { n } => Some(n),
                _ => None,
            },
            |a, n| {
                set_structure(a, FieldId::FILTER_N, |c| {
                    c.derivative = Derivative::Filtered { n }
                })
            },
        )
        .bounds(Bounds::above(0.0))
        .relative(1.0)
        .inactive(filter_n_inactive),
    )
    .visible_if(has_model),
    FieldDef::number(
        FieldId::DEAD_BAND,
        labels::DEAD_BAND,
        Number::new(
            |a| Some(a.tune.cfg.dead_band),
            |a, v| set_structure(a, FieldId::DEAD_BAND, |c| c.dead_band = v),
        )
        .bounds(Bounds::at_least(0.0))
        .linear(DEAD_BAND_STEP, 10.0 * DEAD_BAND_STEP)
        // Whole micro-centimetres: repeated steps do not collect rounding noise.
        .quantum(1e-6)
        .prec(4),
    )
    .visible_if(has_model),
    FieldDef::toggle(
        FieldId::OUTPUT_LIMITS,
        labels::OUTPUT_LIMITS,
        |a| a.tune.cfg.limits.is_some(),
        |a, on| {
            let range = a
                .session
                .finger
                .definition
                .input_range()
                .filter(|(lo, hi)| lo.is_finite() && hi.is_finite() && lo < hi)
                .unwrap_or(DEFAULT_LIMITS);
            set_structure(a, FieldId::OUTPUT_LIMITS, |c| {
                c.limits = match (on, c.limits) {
                    (false, _) => None,
                    (true, Some(l)) => Some(l),
                    (true, None) => Some(range),
                }
            })
        },
    )
    .visible_if(has_model),
    FieldDef::number(
        FieldId::U_MIN,
        labels::U_MIN,
        Number::new(
            |a| a.tune.cfg.limits.map(|l| l.0),
            |a, v| {
                let (_, hi) = a.tune.cfg.limits.unwrap_or(DEFAULT_LIMITS);
                if v >= hi {
                    return Err(AppError::rejected(format!(
                        "expected a number below {} ({hi}), found {v}",
                        labels::U_MAX
                    )));
                }
                set_structure(a, FieldId::U_MIN, |c| c.limits = Some((v, hi)))
            },
        )
        .linear(0.5, 5.0)
        .inactive(|a| limits_inactive(labels::U_MIN, a)),
    )
    .visible_if(has_model),
    FieldDef::number(
        FieldId::U_MAX,
        labels::U_MAX,
        Number::new(
            |a| a.tune.cfg.limits.map(|l| l.1),
            |a, v| {
                let (lo, _) = a.tune.cfg.limits.unwrap_or(DEFAULT_LIMITS);
                if v <= lo {
                    return Err(AppError::rejected(format!(
                        "expected a number above {} ({lo}), found {v}",
                        labels::U_MIN
                    )));
                }
                set_structure(a, FieldId::U_MAX, |c| c.limits = Some((lo, v)))
            },
        )
        .linear(0.5, 5.0)
        .inactive(|a| limits_inactive(labels::U_MAX, a)),
    )
    .visible_if(has_model),
    FieldDef::choice(
        FieldId::ANTI_WINDUP_MODE,
        labels::ANTI_WINDUP,
        Choice::new(
            |_| names(&AntiWindup::NAMES),
            |a| a.tune.cfg.anti_windup.index(),
            |a, i| {
                set_structure(a, FieldId::ANTI_WINDUP_MODE, |c| {
                    // Already back-calculation: keep its Tt.
                    let tt = match c.anti_windup {
                        AntiWindup::BackCalculation { tt } => tt,
                        _ => c.default_tracking_time(),
                    };
                    let name = AntiWindup::NAMES[i % AntiWindup::NAMES.len()];
                    c.anti_windup = AntiWindup::from_name(name, tt).unwrap_or(c.anti_windup);
                })
            },
        )
        .aliases(&[
            ("off", 0),
            ("back-calc", 2),
            ("backcalculation", 2),
            ("back_calculation", 2),
        ]),
    )
    .visible_if(has_model),
    FieldDef::number(
        FieldId::TRACKING_TIME,
        labels::TRACKING_TIME,
        Number::new(
            |a| match a.tune.cfg.anti_windup {
                AntiWindup::BackCalculation { tt } => Some(tt),
                _ => None,
            },
            |a, tt| {
                set_structure(a, FieldId::TRACKING_TIME, |c| {
                    c.anti_windup = AntiWindup::BackCalculation { tt }
                })
            },
        )
        .bounds(Bounds::above(0.0))
        .relative(0.01)
        .prec(4)
        .inactive(tracking_time_inactive),
    )
    .visible_if(has_model),
    FieldDef::choice(
        FieldId::RULE,
        "rule (Enter)",
        Choice::new(
            |_| {
                TuningRule::ALL
                    .iter()
                    .map(|r| r.name().to_string())
                    .collect()
            },
            |a| {
                TuningRule::ALL
                    .iter()
                    .position(|r| *r == a.tune.rule)
                    .unwrap_or(0)
            },
            |a, i| {
                a.tune.rule = TuningRule::ALL[i % TuningRule::ALL.len()];
                Ok(())
            },
        )
        .on_enter(App::apply_rule),
    )
    .visible_if(has_model),
    FieldDef::number(
        FieldId::MS_MAX,
        "Ms bound",
        Number::new(
            |a| Some(a.tune.ms_max),
            |a, v| {
                a.tune.ms_max = v;
                Ok(())
            },
        )
        .bounds(Bounds::at_least(1.0))
        .linear(0.05, 0.5),
    )
    .visible_if(has_model),
    FieldDef::button(FieldId::OPTIMISE, "[ Optimise ]", |a| {
        a.run_optimiser();
        Ok(())
    })
    .visible_if(has_model),
    FieldDef::button(FieldId::ACCEPT_CONTROLLER, "[ Accept controller ]", |a| {
        if !a
            .tune_view
            .as_ref()
            .and_then(|v| v.analysis.as_ref())
            .is_some_and(|x| x.stable)
        {
            return Err(AppError::rejected(
                "the closed loop is not stable: change the gains first",
            ));
        }
        a.done[Step::Tune.index()] = true;
        a.dirty = true;
        a.step = Step::Verify;
        a.say(
            Level::Info,
            "controller accepted: now verify it and the candidate designs on the finger",
        );
        Ok(())
    })
    .visible_if(has_model),
];

impl App {
    /// Validate, analyse and store `cfg` as the working controller (`ultimate_too` when the
    /// P-only loop changed: the plant or the extra integrator).
    /// New gains in `cfg`: back-calculation's Tt follows them while the session's settings
    /// say so ([`crate::session::ControllerSettings::tt_auto`]), as the pipeline's design does.
    pub(crate) fn follow_tracking_time(&self, cfg: &mut PidConfig) {
        if self.session.controller.settings.tt_auto
            && let AntiWindup::BackCalculation { .. } = cfg.anti_windup
        {
            cfg.anti_windup = AntiWindup::BackCalculation {
                tt: cfg.default_tracking_time(),
            };
        }
    }

    pub(crate) fn try_controller(
        &mut self,
        cfg: PidConfig,
        ultimate_too: bool,
    ) -> Result<(), AppError> {
        cfg.validate()?;
        self.tune.cfg = cfg;
        self.refresh_tune(ultimate_too);
        self.invalidate_from(Step::Tune);
        Ok(())
    }

    /// Move the design along the root locus to the varied gain `k` (see
    /// [`super::Action::SetLocusGain`]).
    pub(crate) fn set_locus_gain(&mut self, k: f64) -> Result<(), AppError> {
        if self.session.identification.model.is_none() {
            return Err(AppError::NotReady("no model to tune on yet"));
        }
        if !k.is_finite() || k < 0.0 {
            return Err(AppError::rejected(format!(
                "root locus: the gain must be ≥ 0, found {k}"
            )));
        }
        let g = self.tune.locus_gain;
        set_gains(self, |c| match g {
            LocusGain::Overall => {
                c.kp *= k;
                c.ki *= k;
                c.kd *= k;
            }
            LocusGain::Kp => c.kp = k,
            LocusGain::Ki => c.ki = k,
            LocusGain::Kd => c.kd = k,
        })?;
        let c = &self.tune.cfg;
        let msg = format!(
            "from the root locus: kp {:.4}, ki {:.4}, kd {:.5}",
            c.kp, c.ki, c.kd
        );
        self.say(Level::Info, msg);
        Ok(())
    }

    /// Apply the selected tuning rule to the ultimate point.
    pub(crate) fn apply_rule(&mut self) -> Result<(), AppError> {
        let rule = self.tune.rule;
        let up = self.tune_view.as_ref().and_then(|v| v.ultimate);
        // The one rule step of softpid (`softpid tune` and the session pipeline use it too).
        let g: Gains =
            crate::control::design::rule_gains(up.as_ref(), rule, self.tune.cfg.extra_integrator)?;
        // rule_gains succeeded, so the ultimate point and its period exist.
        let (ku, pu) = up.map_or((0.0, 0.0), |u| (u.ku, u.pu.unwrap_or_default()));
        let mut cfg = self.tune.cfg.clone();
        cfg.kp = g.kp;
        cfg.ki = g.ki;
        cfg.kd = g.kd;
        self.follow_tracking_time(&mut cfg);
        let before = std::mem::replace(&mut self.tune.method, GainSource::Rule(rule));
        self.try_controller(cfg, false)
            .inspect_err(|_| self.tune.method = before)?;
        self.say(
            Level::Info,
            format!(
                "{}: kp {:.4}, ki {:.4}, kd {:.5} (ku {:.4}, Pu {:.4} s)",
                rule.name(),
                g.kp,
                g.ki,
                g.kd,
                ku,
                pu
            ),
        );
        Ok(())
    }

    /// Write the working controller, how it was obtained, and its loop analysis into the
    /// session.
    pub(crate) fn store_controller(&mut self) {
        let cfg = self.tune.cfg.clone();
        // The adoption names the controller the session carries: once the working copy is
        // another one, the session no longer carries a verified (or adopted) controller.
        if !self.adoption_holds(&cfg) {
            self.session.verification.adopted = None;
        }
        let c = &mut self.session.controller;
        // The structure from the working copy, in one place (`ControllerSettings::of_config`),
        // then how its gains were obtained.
        let tt_auto = c.settings.tt_auto;
        c.settings = crate::session::ControllerSettings::of_config(&cfg);
        // Tt keeps following the gains until it is set by hand.
        c.settings.tt_auto = tt_auto
            && matches!(cfg.anti_windup, AntiWindup::BackCalculation { tt } if tt == cfg.default_tracking_time());
        // Limits off on a finger with a range: an explicit choice, which the report states.
        c.settings.unlimited =
            cfg.limits.is_none() && self.session.finger.definition.input_range().is_some();
        c.settings.method = match self.tune.method {
            GainSource::Optimise => TuningMethod::Optimise {
                ms_max: Some(self.tune.ms_max),
            },
            GainSource::Rule(rule) => TuningMethod::Rule { rule },
            GainSource::Manual => TuningMethod::Manual {
                gains: Gains {
                    kp: cfg.kp,
                    ki: cfg.ki,
                    kd: cfg.kd,
                },
            },
        };
        // The record of the one design (`ControllerResult::of_design`), as the pipeline makes it.
        c.result = self.tune_view.as_ref().and_then(|v| {
            let d = crate::control::design::Design {
                ultimate: v.ultimate,
                config: cfg.clone(),
                loop_design: v.design.clone()?,
                optimiser: None,
            };
            Some(ControllerResult::of_design(&d))
        });
    }

    /// Use `m` as the design model: the Tune step starts from it, showing the selected
    /// rule's design (Ziegler–Nichols by default) unless the user typed gains of their own.
    pub fn use_model(&mut self, m: Model) {
        self.tune.cfg.ts = m.ts;
        self.session.identification.model = Some(m);
        // The optimiser's trade-off was on the previous model.
        self.set_tradeoff(Vec::new());
        self.tune_view = None;
        self.refresh_tune(true);
        let c = &self.tune.cfg;
        let untouched = c.kp == 0.0 && c.ki == 0.0 && c.kd == 0.0;
        let from_rule = matches!(self.tune.method, GainSource::Rule(_));
        if untouched || from_rule {
            // No ultimate point: the gains stay as they are and Tune says why.
            let status = self.status.clone();
            if self.apply_rule().is_err() {
                self.status = status;
            }
        }
        self.invalidate_from(Step::Tune);
    }

    /// Recompute the Tune view; `ultimate_too` when the plant or extra integrator changed.
    pub(crate) fn refresh_tune(&mut self, ultimate_too: bool) {
        let Some(m) = &self.session.identification.model else {
            self.tune_view = None;
            return;
        };
        let plant = match Tf::from_model(m) {
            Ok(p) => p,
            Err(e) => {
                self.tune_view = Some(TuneView {
                    error: Some(e.to_string()),
                    ..TuneView::default()
                });
                return;
            }
        };
        let keep = if ultimate_too {
            None
        } else {
            self.tune_view.as_ref().map(|v| v.ultimate)
        };
        self.tune_view = Some(TuneView::compute(
            &plant,
            &self.tune.cfg,
            self.tune.locus_gain,
            keep,
        ));
        self.store_controller();
    }

    /// The optimiser's trade-off curve (Ms bound, model ramp RMSE): into the session
    /// (`controller.tradeoff`) and the Tune view.
    pub(crate) fn set_tradeoff(&mut self, curve: Vec<(f64, Option<f64>)>) {
        self.session.controller.tradeoff = curve
            .iter()
            .map(|&(ms_max, ramp_rmse)| crate::session::TradeoffPoint { ms_max, ramp_rmse })
            .collect();
        self.tradeoff = curve;
    }

    /// Start the optimiser job from the current gains (or Ziegler–Nichols when all zero).
    pub(crate) fn run_optimiser(&mut self) {
        let Some(m) = &self.session.identification.model else {
            self.say(Level::Error, "no model to tune on yet");
            return;
        };
        let plant = match Tf::from_model(m) {
            Ok(p) => p,
            Err(e) => {
                self.say(Level::Error, e.to_string());
                return;
            }
        };
        let cfg = self.tune.cfg.clone();
        let start = crate::control::Gains {
            kp: cfg.kp,
            ki: cfg.ki,
            kd: cfg.kd,
        };
        if start.kp == 0.0 && start.ki == 0.0 && start.kd == 0.0 {
            self.say(
                Level::Error,
                "apply a tuning rule first: the optimiser starts from the current gains",
            );
            return;
        }
        let ms_max = self.tune.ms_max;
        self.spawn(JobKind::Optimise, 0, move |ctx| {
            use crate::control::optimise::{OptimiseOptions, optimise};
            let template = crate::control::Pid::new(cfg)?;
            ctx.progress(0.05, "optimising");
            let opt = OptimiseOptions::new(ms_max);
            let res = optimise(&template, &plant, start, &opt)?;
            let bounds = crate::control::design::tradeoff_bounds(ms_max);
            let mut curve = Vec::new();
            for (i, b) in bounds.iter().enumerate() {
                if ctx.cancelled() {
                    return Err(AppError::Cancelled);
                }
                ctx.progress(0.2 + 0.8 * i as f64 / 5.0, format!("trade-off Ms ≤ {b:.2}"));
                let o = OptimiseOptions {
                    ms_max: *b,
                    max_iter: 120,
                    ..opt.clone()
                };
                curve.push((
                    *b,
                    optimise(&template, &plant, start, &o).ok().map(|r| r.rmse),
                ));
            }
            Ok(JobOutput::Optimised {
                gains: res.gains,
                rmse: res.rmse,
                ms: res.ms,
                tradeoff: curve,
            })
        });
    }
}
