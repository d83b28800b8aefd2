//! The editable fields of each step: what they show, how ←/→ change them (fine steps, or
//! 10× coarse steps), how typed text is parsed and validated, and what Enter does.
//!
//! Values keep the units of the core types: finger fields in the definition's simulation
//! units (SoMo's, world scale X; see README "Fingers"), PRBS levels in actuation units and
//! times in s, PID gains of the parallel form. A typed value that does not parse or that the
//! core rejects is never applied: [`App::set_field`] returns the message instead.

use super::{App, Level, Prompt, PromptTarget, Step};
use crate::control::{AntiWindup, Derivative, Gains, LocusGain, PidConfig, TuningRule};
use crate::experiment::PrbsKind;
use crate::plant::{FingerDef, PerJoint};

/// Identifies one editable field or button.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FieldId {
    /// Finger definition file.
    FingerPreset,
    /// Number of links N.
    Links,
    /// Joint stiffness (same at every joint).
    Stiffness,
    /// Mass per link, kg.
    Mass,
    /// Dry-friction bound per joint.
    Friction,
    /// Gravity (sim units).
    Gravity,
    /// Tip mass, kg.
    TipMass,
    /// Measurement noise std, cm.
    Noise,
    /// Input at which the chain is drawn.
    PreviewInput,
    /// Button: accept the finger.
    UseFinger,
    /// PRBS kind (random / MLS).
    Kind,
    /// Low level.
    Low,
    /// High level.
    High,
    /// Hold / clock period, s.
    Hold,
    /// Duration after the warm-up, s.
    Duration,
    /// Warm-up length, s.
    Warmup,
    /// Warm-up level.
    WarmupLevel,
    /// Seed (random) or register length (MLS).
    SeedOrRegister,
    /// Button: run the experiment.
    RunExperiment,
    /// Button: import a dataset CSV.
    ImportCsv,
    /// ARX or ARMAX.
    Structure,
    /// Smallest order of the table.
    MinOrder,
    /// Largest order of the table.
    MaxOrder,
    /// nc rule.
    NcMode,
    /// Trials (PRBS seeds) per order.
    Trials,
    /// Remove the means.
    Detrend,
    /// Fraction of the record for estimation.
    EstFraction,
    /// Button: run the order table.
    RunIdentify,
    /// Button: accept the model.
    AcceptModel,
    /// Which gain the root locus varies.
    LocusGain,
    /// Proportional gain.
    Kp,
    /// Integral gain.
    Ki,
    /// Derivative gain.
    Kd,
    /// Extra integrator Ts/(z−1).
    ExtraIntegrator,
    /// Derivative discretisation (forward / backward / filtered).
    DerivativeForm,
    /// Filter coefficient N (rad/s) of the filtered derivative; "—" and not editable with
    /// the other derivatives.
    FilterN,
    /// Integrator dead-band on |e|, cm (0 = off).
    DeadBand,
    /// Output limits on or off.
    OutputLimits,
    /// Lower output limit (actuation units); "—" while the output is unlimited.
    UMin,
    /// Upper output limit (actuation units); "—" while the output is unlimited.
    UMax,
    /// Anti-windup scheme (none / clamping / back-calculation).
    AntiWindupMode,
    /// Tracking time Tt (s) of back-calculation; "—" with the other schemes.
    TrackingTime,
    /// Tuning rule (Enter applies it).
    Rule,
    /// Ms bound of the optimiser.
    MsMax,
    /// Button: run the optimiser.
    Optimise,
    /// Button: accept the controller.
    AcceptController,
    /// Button: run the plant verification (every candidate on the finger).
    RunVerification,
    /// Button: adopt the recommended candidate.
    AdoptRecommended,
    /// Live simulation speed.
    SimSpeed,
    /// Button: run / pause / resume the live simulation.
    SimRun,
    /// Button: restart the live simulation.
    SimRestart,
    /// Baseline overlay.
    SimBaseline,
    /// Button: run the robustness sweep.
    SimSweep,
    /// Button: save the session.
    Save,
    /// Button: save the session to a new path.
    SaveAs,
    /// Button: open a session.
    Open,
    /// Button: export the report.
    ExportReport,
    /// Button: export the C controller.
    ExportC,
}

/// How a field is edited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// A number: ←/→ steps, Enter types a value.
    Number,
    /// One of several values: ←/→ or Enter cycle.
    Choice,
    /// On/off: ←/→ or Enter flip.
    Toggle,
    /// An action run by Enter.
    Button,
}

/// One row of a step's field list, as shown.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Which field.
    pub id: FieldId,
    /// Label.
    pub label: &'static str,
    /// Value as shown (fixed precision, units).
    pub value: String,
    /// Value as typed text (full precision) for editing.
    pub raw: String,
    /// How it is edited.
    pub kind: FieldKind,
}

fn num(id: FieldId, label: &'static str, v: f64, prec: usize, unit: &str) -> Field {
    Field {
        id,
        label,
        value: if unit.is_empty() {
            format!("{v:.prec$}")
        } else {
            format!("{v:.prec$} {unit}")
        },
        raw: format!("{v}"),
        kind: FieldKind::Number,
    }
}

fn choice(id: FieldId, label: &'static str, v: impl Into<String>) -> Field {
    let v = v.into();
    Field {
        id,
        label,
        raw: v.clone(),
        value: v,
        kind: FieldKind::Choice,
    }
}

fn toggle(id: FieldId, label: &'static str, on: bool) -> Field {
    let v = if on { "on" } else { "off" };
    Field {
        id,
        label,
        value: v.into(),
        raw: v.into(),
        kind: FieldKind::Toggle,
    }
}

/// A number field that does not apply in the current configuration: shown as "—", and
/// [`App::inactive_reason`] says why it cannot be edited.
fn not_applicable(id: FieldId, label: &'static str) -> Field {
    Field {
        id,
        label,
        value: "—".into(),
        raw: String::new(),
        kind: FieldKind::Number,
    }
}

fn button(id: FieldId, label: &'static str) -> Field {
    Field {
        id,
        label,
        value: String::new(),
        raw: String::new(),
        kind: FieldKind::Button,
    }
}

fn per_joint(p: &PerJoint) -> f64 {
    match p {
        PerJoint::All(v) => *v,
        PerJoint::Each(v) => v.iter().sum::<f64>() / v.len().max(1) as f64,
    }
}

fn parse_number(label: &str, text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{label}: `{text}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{label}: `{text}` is not a finite number"));
    }
    Ok(v)
}

/// Name of a locus gain.
pub fn locus_gain_name(g: LocusGain) -> &'static str {
    match g {
        LocusGain::Overall => "overall K",
        LocusGain::Kp => "kp",
        LocusGain::Ki => "ki",
        LocusGain::Kd => "kd",
    }
}

/// Name of a derivative discretisation.
pub fn derivative_name(d: Derivative) -> String {
    match d {
        Derivative::Forward => "forward".into(),
        Derivative::Backward => "backward".into(),
        Derivative::Filtered { n } => format!("filtered N={n}"),
    }
}

/// Name of a derivative discretisation without its filter coefficient (the Tune step's
/// choice; N has its own field).
pub fn derivative_kind_name(d: Derivative) -> &'static str {
    match d {
        Derivative::Forward => "forward",
        Derivative::Backward => "backward",
        Derivative::Filtered { .. } => "filtered",
    }
}

/// Name of an anti-windup scheme (its tracking time has its own field).
pub fn anti_windup_name(a: AntiWindup) -> &'static str {
    match a {
        AntiWindup::None => "none",
        AntiWindup::Clamping => "clamping",
        AntiWindup::BackCalculation { .. } => "back-calculation",
    }
}

/// Labels of the Tune step's controller-structure fields, as the screen shows them.
pub mod labels {
    /// [`super::FieldId::FilterN`].
    pub const FILTER_N: &str = "filter N (rad/s)";
    /// [`super::FieldId::DeadBand`].
    pub const DEAD_BAND: &str = "dead-band (cm)";
    /// [`super::FieldId::OutputLimits`].
    pub const OUTPUT_LIMITS: &str = "output limits";
    /// [`super::FieldId::UMin`].
    pub const U_MIN: &str = "u min";
    /// [`super::FieldId::UMax`].
    pub const U_MAX: &str = "u max";
    /// [`super::FieldId::AntiWindupMode`].
    pub const ANTI_WINDUP: &str = "anti-windup";
    /// [`super::FieldId::TrackingTime`].
    pub const TRACKING_TIME: &str = "tracking time Tt (s)";
    /// [`super::FieldId::RunVerification`].
    pub const RUN_VERIFICATION: &str = "[ Run verification on the finger ]";
    /// [`super::FieldId::AdoptRecommended`].
    pub const ADOPT_RECOMMENDED: &str = "[ Adopt recommended ]";
}

/// Filter coefficient given to a derivative switched to filtered, rad/s.
pub const DEFAULT_FILTER_N: f64 = 100.0;
/// Output limits given when they are turned on and the finger defines no input range.
pub const DEFAULT_LIMITS: (f64, f64) = (0.0, 40.0);
/// Fine step of the dead-band, cm (the coarse step is 10×).
pub const DEAD_BAND_STEP: f64 = 0.0005;

/// Tracking time given to back-calculation: Tt = √(Ti·Td) with a derivative, Ti without
/// (Åström–Hägglund), Ti = kp/ki, Td = kd/kp; 10·Ts when the gains give no Ti; never
/// below Ts.
pub fn default_tracking_time(cfg: &PidConfig) -> f64 {
    let ti = cfg.kp / cfg.ki;
    let td = cfg.kd / cfg.kp;
    let tt = if !(ti.is_finite() && ti > 0.0) {
        10.0 * cfg.ts
    } else if td.is_finite() && td > 0.0 {
        (ti * td).sqrt()
    } else {
        ti
    };
    tt.max(cfg.ts)
}

fn parse_on_off(label: &str, text: &str) -> Result<bool, String> {
    match text.trim() {
        "on" | "true" | "yes" => Ok(true),
        "off" | "false" | "no" => Ok(false),
        _ => Err(format!("{label}: expected on or off, found `{text}`")),
    }
}

/// The new value after one fine (1 %) or coarse (10 %) relative step, with `abs` as the
/// step from zero.
fn rel_step(v: f64, dir: i32, coarse: bool, abs: f64) -> f64 {
    let f = if coarse { 0.1 } else { 0.01 };
    let d = if v == 0.0 {
        abs * if coarse { 10.0 } else { 1.0 }
    } else {
        v.abs() * f
    };
    v + dir as f64 * d
}

impl App {
    /// The fields of `step`, in display order.
    pub fn fields(&self, step: Step) -> Vec<Field> {
        use FieldId as F;
        match step {
            Step::Finger => {
                let d = &self.session.finger.definition;
                let preset = self
                    .presets
                    .get(self.finger.preset)
                    .map(|p| p.name.clone())
                    .unwrap_or_default();
                vec![
                    choice(F::FingerPreset, "definition", preset),
                    num(F::Links, "links N", d.links.count as f64, 0, ""),
                    num(
                        F::Stiffness,
                        "stiffness k",
                        per_joint(&d.joints.stiffness),
                        3,
                        "",
                    ),
                    num(F::Mass, "link mass", d.links.mass, 4, "kg"),
                    num(
                        F::Friction,
                        "friction",
                        per_joint(&d.joints.friction),
                        3,
                        "",
                    ),
                    num(F::Gravity, "gravity", d.environment.gravity, 2, ""),
                    num(F::TipMass, "tip mass", d.tip.mass, 4, "kg"),
                    num(F::Noise, "noise std", d.measurement.noise_std, 4, "cm"),
                    num(F::PreviewInput, "drawn at u", self.finger.preview_u, 2, ""),
                    button(F::UseFinger, "[ Use this finger ]"),
                ]
            }
            Step::Experiment => {
                let d = &self.session.experiment.design;
                let (kind, seed_label, seed) = match d.kind {
                    PrbsKind::Random { seed } => ("random", "seed", seed as f64),
                    PrbsKind::Mls { register_length } => {
                        ("mls", "register n", register_length as f64)
                    }
                };
                vec![
                    choice(F::Kind, "kind", kind),
                    num(F::Low, "low level", d.low, 2, ""),
                    num(F::High, "high level", d.high, 2, ""),
                    num(F::Hold, "hold", d.hold, 3, "s"),
                    num(F::Duration, "duration", d.duration, 2, "s"),
                    num(F::Warmup, "warm-up", d.warmup, 2, "s"),
                    num(F::WarmupLevel, "warm-up level", d.warmup_level, 2, ""),
                    num(F::SeedOrRegister, seed_label, seed, 0, ""),
                    button(F::RunExperiment, "[ Run experiment ]"),
                    button(F::ImportCsv, "[ Import CSV… ]"),
                ]
            }
            Step::Tune => {
                if self.session.identification.model.is_none() {
                    return Vec::new();
                }
                let c = &self.tune.cfg;
                let rule = TuningRule::ALL
                    .get(self.tune.rule)
                    .map(|r| r.name())
                    .unwrap_or("zn");
                vec![
                    choice(
                        F::LocusGain,
                        "locus varies",
                        locus_gain_name(self.tune.locus_gain),
                    ),
                    num(F::Kp, "kp", c.kp, 4, ""),
                    num(F::Ki, "ki", c.ki, 4, ""),
                    num(F::Kd, "kd", c.kd, 5, ""),
                    toggle(F::ExtraIntegrator, "extra integrator", c.extra_integrator),
                    choice(
                        F::DerivativeForm,
                        "derivative",
                        derivative_kind_name(c.derivative),
                    ),
                    match c.derivative {
                        Derivative::Filtered { n } => num(F::FilterN, labels::FILTER_N, n, 2, ""),
                        _ => not_applicable(F::FilterN, labels::FILTER_N),
                    },
                    num(F::DeadBand, labels::DEAD_BAND, c.dead_band, 4, ""),
                    toggle(F::OutputLimits, labels::OUTPUT_LIMITS, c.limits.is_some()),
                    match c.limits {
                        Some((lo, _)) => num(F::UMin, labels::U_MIN, lo, 2, ""),
                        None => not_applicable(F::UMin, labels::U_MIN),
                    },
                    match c.limits {
                        Some((_, hi)) => num(F::UMax, labels::U_MAX, hi, 2, ""),
                        None => not_applicable(F::UMax, labels::U_MAX),
                    },
                    choice(
                        F::AntiWindupMode,
                        labels::ANTI_WINDUP,
                        anti_windup_name(c.anti_windup),
                    ),
                    match c.anti_windup {
                        AntiWindup::BackCalculation { tt } => {
                            num(F::TrackingTime, labels::TRACKING_TIME, tt, 4, "")
                        }
                        _ => not_applicable(F::TrackingTime, labels::TRACKING_TIME),
                    },
                    choice(F::Rule, "rule (Enter)", rule),
                    num(F::MsMax, "Ms bound", self.tune.ms_max, 2, ""),
                    button(F::Optimise, "[ Optimise ]"),
                    button(F::AcceptController, "[ Accept controller ]"),
                ]
            }
            Step::Verify => vec![
                button(F::RunVerification, labels::RUN_VERIFICATION),
                button(F::AdoptRecommended, labels::ADOPT_RECOMMENDED),
            ],
            Step::Report => vec![
                button(F::Save, "[ Save ]"),
                button(F::SaveAs, "[ Save as… ]"),
                button(F::Open, "[ Open… ]"),
                button(F::ExportReport, "[ Export report… ]"),
                button(F::ExportC, "[ Export C controller… ]"),
            ],
            Step::Identify => {
                let st = &self.session.identification.settings;
                vec![
                    choice(F::Structure, "structure", App::structure_name(st.structure)),
                    num(F::MinOrder, "min order", st.min_order as f64, 0, ""),
                    num(F::MaxOrder, "max order", st.max_order as f64, 0, ""),
                    choice(
                        F::NcMode,
                        "ARMAX nc",
                        App::nc_mode_name(self.session.identification.settings.nc_mode),
                    ),
                    num(F::Trials, "trials", st.trials as f64, 0, ""),
                    toggle(F::Detrend, "detrend", st.detrend),
                    num(
                        F::EstFraction,
                        "estimation part",
                        st.estimation_fraction,
                        2,
                        "",
                    ),
                    button(F::RunIdentify, "[ Run identification ]"),
                ]
            }
            Step::Validate => {
                if self.session.identification.model.is_none() {
                    Vec::new()
                } else {
                    vec![button(F::AcceptModel, "[ Accept model ]")]
                }
            }
            Step::Simulate => {
                let running = self.job(super::JobKind::Simulate).is_some();
                let run = match (running, self.sim.paused) {
                    (true, false) => "[ Pause ]",
                    (true, true) => "[ Resume ]",
                    (false, _) => "[ Run ▶ ]",
                };
                vec![
                    choice(F::SimSpeed, "speed", self.sim.speed.name()),
                    button(F::SimRun, run),
                    button(F::SimRestart, "[ Restart ]"),
                    toggle(F::SimBaseline, "baseline overlay", self.sim.baseline_on),
                    button(F::SimSweep, "[ Robustness sweep ]"),
                ]
            }
        }
    }

    /// Length of the selectable list of `step` (fields plus table rows).
    pub fn list_len(&self, step: Step) -> usize {
        let rows = match step {
            Step::Identify => self
                .session
                .identification
                .order_table
                .as_ref()
                .map_or(0, |t| t.rows.len()),
            Step::Verify => self
                .session
                .verification
                .result
                .as_ref()
                .map_or(0, |v| v.candidates.len()),
            _ => 0,
        };
        self.fields(step).len() + rows
    }

    /// The selected field of the current step.
    pub fn selected_field(&self) -> Option<Field> {
        self.fields(self.step)
            .into_iter()
            .nth(self.selected[self.step.index()])
    }

    /// Apply one ←/→ step to a field.
    pub(crate) fn adjust(&mut self, id: FieldId, dir: i32, coarse: bool) {
        use FieldId as F;
        let dir = dir.signum();
        let big = if coarse { 10.0 } else { 1.0 };
        let r = match id {
            F::FingerPreset => {
                let n = self.presets.len().max(1);
                let i = (self.finger.preset as i64 + dir as i64).rem_euclid(n as i64) as usize;
                self.load_preset(i)
            }
            F::Links => {
                let n = (self.session.finger.definition.links.count as i64
                    + dir as i64 * if coarse { 5 } else { 1 })
                .max(1);
                self.set_field(id, &n.to_string())
            }
            F::Stiffness | F::Mass | F::Friction | F::Gravity | F::TipMass | F::Noise => {
                let cur = self.field_value(id);
                let abs = match id {
                    F::Mass | F::TipMass => 0.001,
                    F::Noise => 0.0005,
                    F::Friction => 0.01,
                    _ => 1.0,
                };
                let v = rel_step(cur, dir, coarse, abs).max(0.0);
                self.set_field(id, &format!("{v}"))
            }
            F::PreviewInput | F::Low | F::High | F::WarmupLevel => {
                let v = self.field_value(id) + dir as f64 * 0.5 * big;
                self.set_field(id, &format!("{v}"))
            }
            F::Hold => {
                let ts = self.session.experiment.design.ts;
                let v = (self.session.experiment.design.hold + dir as f64 * ts * big).max(ts);
                self.set_field(id, &format!("{v}"))
            }
            F::Duration | F::Warmup => {
                let v = (self.field_value(id) + dir as f64 * 0.5 * big).max(0.0);
                self.set_field(id, &format!("{v}"))
            }
            F::SeedOrRegister => {
                let v = (self.field_value(id) + dir as f64 * big).max(0.0);
                self.set_field(id, &format!("{v}"))
            }
            F::Kind => self.set_field(
                id,
                if matches!(self.session.experiment.design.kind, PrbsKind::Random { .. }) {
                    "mls"
                } else {
                    "random"
                },
            ),
            F::Kp | F::Ki | F::Kd => {
                let v = rel_step(self.field_value(id), dir, coarse, 0.01);
                self.set_field(id, &format!("{v}"))
            }
            F::MsMax => {
                let v = (self.tune.ms_max + dir as f64 * 0.05 * big).max(1.05);
                self.set_field(id, &format!("{v}"))
            }
            F::LocusGain => {
                let all = [
                    LocusGain::Overall,
                    LocusGain::Kp,
                    LocusGain::Ki,
                    LocusGain::Kd,
                ];
                let i = all
                    .iter()
                    .position(|g| *g == self.tune.locus_gain)
                    .unwrap_or(0) as i64;
                self.tune.locus_gain = all[(i + dir as i64).rem_euclid(4) as usize];
                self.refresh_tune(false);
                Ok(())
            }
            F::ExtraIntegrator => {
                let on = !self.tune.cfg.extra_integrator;
                self.set_field(id, if on { "on" } else { "off" })
            }
            F::DerivativeForm => {
                let names = ["forward", "backward", "filtered"];
                let cur = match self.tune.cfg.derivative {
                    Derivative::Forward => 0,
                    Derivative::Backward => 1,
                    Derivative::Filtered { .. } => 2,
                };
                let next = names[(cur + dir as i64).rem_euclid(3) as usize];
                self.set_field(id, next)
            }
            F::FilterN | F::UMin | F::UMax | F::TrackingTime
                if self.inactive_reason(id).is_some() =>
            {
                Err(self.inactive_reason(id).unwrap_or_default())
            }
            F::FilterN => {
                let v = rel_step(self.field_value(id), dir, coarse, 1.0);
                self.set_field(id, &format!("{v}"))
            }
            F::TrackingTime => {
                let v = rel_step(self.field_value(id), dir, coarse, self.tune.cfg.ts);
                self.set_field(id, &format!("{v}"))
            }
            F::DeadBand => {
                let v = self.tune.cfg.dead_band + dir as f64 * DEAD_BAND_STEP * big;
                // Whole micro-centimetres: repeated steps do not collect rounding noise.
                let v = ((v * 1e6).round() / 1e6).max(0.0);
                self.set_field(id, &format!("{v}"))
            }
            F::UMin | F::UMax => {
                let v = self.field_value(id) + dir as f64 * 0.5 * big;
                self.set_field(id, &format!("{v}"))
            }
            F::OutputLimits => {
                let on = self.tune.cfg.limits.is_none();
                self.set_field(id, if on { "on" } else { "off" })
            }
            F::AntiWindupMode => {
                let names = ["none", "clamping", "back-calculation"];
                let cur = match self.tune.cfg.anti_windup {
                    AntiWindup::None => 0,
                    AntiWindup::Clamping => 1,
                    AntiWindup::BackCalculation { .. } => 2,
                };
                let next = names[(cur + dir as i64).rem_euclid(3) as usize];
                self.set_field(id, next)
            }
            F::Rule => {
                let n = TuningRule::ALL.len() as i64;
                self.tune.rule = (self.tune.rule as i64 + dir as i64).rem_euclid(n) as usize;
                Ok(())
            }
            F::Structure => {
                let st = &mut self.session.identification.settings;
                st.structure = match st.structure {
                    crate::ident::Structure::Arx => crate::ident::Structure::Armax,
                    crate::ident::Structure::Armax => crate::ident::Structure::Arx,
                };
                self.invalidate_from(Step::Identify);
                Ok(())
            }
            F::NcMode => {
                use crate::ident::order_table::NcMode;
                self.session.identification.settings.nc_mode =
                    match self.session.identification.settings.nc_mode {
                        NcMode::Equal => NcMode::One,
                        NcMode::One => NcMode::Equal,
                    };
                self.invalidate_from(Step::Identify);
                Ok(())
            }
            F::Detrend => {
                let st = &mut self.session.identification.settings;
                st.detrend = !st.detrend;
                self.invalidate_from(Step::Identify);
                Ok(())
            }
            F::MinOrder | F::MaxOrder | F::Trials => {
                let st = &self.session.identification.settings;
                let cur = match id {
                    F::MinOrder => st.min_order,
                    F::MaxOrder => st.max_order,
                    _ => st.trials,
                } as i64;
                let v = (cur + dir as i64).max(1);
                self.set_field(id, &v.to_string())
            }
            F::EstFraction => {
                let v = self.session.identification.settings.estimation_fraction
                    + dir as f64 * if coarse { 0.1 } else { 0.05 };
                self.set_field(id, &format!("{:.2}", v.clamp(0.1, 1.0)))
            }
            F::RunIdentify | F::AcceptModel => Ok(()),
            F::SimSpeed => {
                self.sim.speed = if dir > 0 {
                    self.sim.speed.next()
                } else {
                    self.sim.speed.next().next()
                };
                self.sim_control();
                Ok(())
            }
            F::SimBaseline => {
                self.sim.baseline_on = !self.sim.baseline_on;
                Ok(())
            }
            F::SimRun | F::SimRestart | F::SimSweep => Ok(()),
            F::UseFinger
            | F::RunExperiment
            | F::ImportCsv
            | F::Optimise
            | F::AcceptController
            | F::RunVerification
            | F::AdoptRecommended
            | F::Save
            | F::SaveAs
            | F::Open
            | F::ExportReport
            | F::ExportC => Ok(()),
        };
        if let Err(msg) = r {
            self.say(Level::Error, msg);
        }
    }

    fn field_value(&self, id: FieldId) -> f64 {
        use FieldId as F;
        let d = &self.session.finger.definition;
        match id {
            F::Stiffness => per_joint(&d.joints.stiffness),
            F::Mass => d.links.mass,
            F::Friction => per_joint(&d.joints.friction),
            F::Gravity => d.environment.gravity,
            F::TipMass => d.tip.mass,
            F::Noise => d.measurement.noise_std,
            F::PreviewInput => self.finger.preview_u,
            F::Low => self.session.experiment.design.low,
            F::High => self.session.experiment.design.high,
            F::Duration => self.session.experiment.design.duration,
            F::Warmup => self.session.experiment.design.warmup,
            F::WarmupLevel => self.session.experiment.design.warmup_level,
            F::SeedOrRegister => match self.session.experiment.design.kind {
                PrbsKind::Random { seed } => seed as f64,
                PrbsKind::Mls { register_length } => register_length as f64,
            },
            F::Kp => self.tune.cfg.kp,
            F::Ki => self.tune.cfg.ki,
            F::Kd => self.tune.cfg.kd,
            F::DeadBand => self.tune.cfg.dead_band,
            F::FilterN => match self.tune.cfg.derivative {
                Derivative::Filtered { n } => n,
                _ => 0.0,
            },
            F::UMin => self.tune.cfg.limits.map_or(0.0, |l| l.0),
            F::UMax => self.tune.cfg.limits.map_or(0.0, |l| l.1),
            F::TrackingTime => match self.tune.cfg.anti_windup {
                AntiWindup::BackCalculation { tt } => tt,
                _ => 0.0,
            },
            _ => 0.0,
        }
    }

    fn load_preset(&mut self, i: usize) -> Result<(), String> {
        let Some(p) = self.presets.get(i).cloned() else {
            return Err("no such finger definition".into());
        };
        let def = match &p.path {
            None => FingerDef::default_finger(),
            Some(path) => FingerDef::load(path).map_err(|e| e.to_string())?,
        };
        self.session.finger.definition = def;
        self.session.finger.source = match &p.path {
            Some(path) => Some(path.display().to_string()),
            None => Some("assets/fingers/somo-finger.toml".into()),
        };
        self.finger.preset = i;
        self.finger_changed();
        self.say(Level::Info, format!("finger: {}", p.name));
        Ok(())
    }

    fn finger_changed(&mut self) {
        self.refresh_finger();
        self.refresh_experiment();
        self.invalidate_from(Step::Finger);
    }

    fn design_changed(&mut self) {
        self.refresh_experiment();
        self.invalidate_from(Step::Experiment);
    }

    /// Set a field from text; invalid values are rejected with a message naming the field.
    pub fn set_field(&mut self, id: FieldId, text: &str) -> Result<(), String> {
        use FieldId as F;
        let label = self
            .fields(self.step_of(id))
            .into_iter()
            .find(|f| f.id == id)
            .map(|f| f.label)
            .unwrap_or("value");
        let finger_key = match id {
            F::Links => Some("links.count"),
            F::Stiffness => Some("joints.stiffness"),
            F::Mass => Some("links.mass"),
            F::Friction => Some("joints.friction"),
            F::Gravity => Some("environment.gravity"),
            F::TipMass => Some("tip.mass"),
            F::Noise => Some("measurement.noise_std"),
            _ => None,
        };
        if let Some(key) = finger_key {
            let v = parse_number(label, text)?;
            let value = if id == F::Links {
                if v.fract() != 0.0 || v < 1.0 {
                    return Err(format!(
                        "{label}: expected a whole number ≥ 1, found {text}"
                    ));
                }
                format!("{}", v as i64)
            } else {
                format!("{v:?}")
            };
            let mut def = self.session.finger.definition.clone();
            def.set(key, &value).map_err(|e| e.to_string())?;
            self.session.finger.definition = def;
            self.finger_changed();
            self.say(Level::Info, format!("{label} = {value}"));
            return Ok(());
        }
        match id {
            F::PreviewInput => {
                self.finger.preview_u = parse_number(label, text)?;
                self.refresh_finger();
                Ok(())
            }
            F::Kind => {
                let kind = match text {
                    "random" => PrbsKind::Random {
                        seed: self.session.experiment.design.seed().unwrap_or(1),
                    },
                    "mls" => PrbsKind::Mls { register_length: 7 },
                    _ => return Err(format!("kind: expected random or mls, found `{text}`")),
                };
                let mut d = self.session.experiment.design.clone();
                d.kind = kind;
                if let PrbsKind::Mls { .. } = kind
                    && let Some(p) = (crate::experiment::PrbsDesign {
                        duration: 0.0,
                        ..d.clone()
                    })
                    .mls_period()
                {
                    d.duration = p;
                }
                self.try_design(d, label)
            }
            F::Low | F::High | F::Hold | F::Duration | F::Warmup | F::WarmupLevel => {
                let v = parse_number(label, text)?;
                let mut d = self.session.experiment.design.clone();
                match id {
                    F::Low => d.low = v,
                    F::High => d.high = v,
                    F::Hold => d.hold = (v / d.ts).round() * d.ts,
                    F::Duration => d.duration = v,
                    F::Warmup => d.warmup = v,
                    _ => d.warmup_level = v,
                }
                if id == F::Hold
                    && (v / self.session.experiment.design.ts
                        - (v / self.session.experiment.design.ts).round())
                    .abs()
                        > 1e-9
                {
                    return Err(format!(
                        "{label}: {v} s is not a whole multiple of the sample time {} s",
                        self.session.experiment.design.ts
                    ));
                }
                self.try_design(d, label)
            }
            F::SeedOrRegister => {
                let v = parse_number(label, text)?;
                if v < 0.0 || v.fract() != 0.0 {
                    return Err(format!(
                        "{label}: expected a whole number ≥ 0, found {text}"
                    ));
                }
                let mut d = self.session.experiment.design.clone();
                match &mut d.kind {
                    PrbsKind::Random { seed } => *seed = v as u64,
                    PrbsKind::Mls { register_length } => {
                        *register_length = v as u32;
                        if let Some(p) = d.mls_period() {
                            d.duration = p;
                        }
                    }
                }
                self.try_design(d, label)
            }
            F::MinOrder | F::MaxOrder | F::Trials => {
                let v = parse_number(label, text)?;
                if v < 1.0 || v.fract() != 0.0 {
                    return Err(format!(
                        "{label}: expected a whole number ≥ 1, found {text}"
                    ));
                }
                let v = v as usize;
                let st = &self.session.identification.settings;
                let (lo, hi) = match id {
                    F::MinOrder => (v, st.max_order.max(v)),
                    F::MaxOrder => (st.min_order.min(v), v),
                    _ => (st.min_order, st.max_order),
                };
                if hi > crate::ident::MAX_ORDER {
                    return Err(format!(
                        "{label}: orders go up to {}, found {hi}",
                        crate::ident::MAX_ORDER
                    ));
                }
                if id == F::Trials && v > 32 {
                    return Err(format!("{label}: at most 32 trials, found {v}"));
                }
                let st = &mut self.session.identification.settings;
                st.min_order = lo;
                st.max_order = hi;
                if id == F::Trials {
                    st.trials = v;
                }
                self.invalidate_from(Step::Identify);
                Ok(())
            }
            F::EstFraction => {
                let v = parse_number(label, text)?;
                if !(0.1..=1.0).contains(&v) {
                    return Err(format!(
                        "{label}: expected a fraction in [0.1, 1], found {v}"
                    ));
                }
                self.session.identification.settings.estimation_fraction = v;
                self.invalidate_from(Step::Identify);
                Ok(())
            }
            F::Kp | F::Ki | F::Kd => {
                let v = parse_number(label, text)?;
                let mut cfg = self.tune.cfg.clone();
                match id {
                    F::Kp => cfg.kp = v,
                    F::Ki => cfg.ki = v,
                    _ => cfg.kd = v,
                }
                // The method goes into the session with the gains: set it first.
                let before = std::mem::replace(&mut self.tune.method, "manual".into());
                if let Err(e) = self.try_controller(cfg, false) {
                    self.tune.method = before;
                    return Err(e);
                }
                Ok(())
            }
            F::ExtraIntegrator => {
                let on = parse_on_off(label, text)?;
                let mut cfg = self.tune.cfg.clone();
                cfg.extra_integrator = on;
                // The forward derivative is proper only with the extra integrator.
                if !on && cfg.derivative == Derivative::Forward {
                    cfg.derivative = Derivative::Backward;
                }
                self.try_controller(cfg, true)
            }
            F::DerivativeForm => {
                let mut cfg = self.tune.cfg.clone();
                cfg.derivative = match text {
                    "forward" => Derivative::Forward,
                    "backward" => Derivative::Backward,
                    // Already filtered: keep its N.
                    "filtered" => match cfg.derivative {
                        Derivative::Filtered { n } => Derivative::Filtered { n },
                        _ => Derivative::Filtered {
                            n: DEFAULT_FILTER_N,
                        },
                    },
                    _ => {
                        return Err(format!(
                            "{label}: expected forward, backward or filtered, found `{text}`"
                        ));
                    }
                };
                self.try_controller(cfg, false)
            }
            F::FilterN
            | F::DeadBand
            | F::OutputLimits
            | F::UMin
            | F::UMax
            | F::AntiWindupMode
            | F::TrackingTime => self.set_structure(id, label, text),
            F::MsMax => {
                let v = parse_number(label, text)?;
                if v < 1.0 {
                    return Err(format!("{label}: Ms is at least 1, found {v}"));
                }
                self.tune.ms_max = v;
                Ok(())
            }
            F::LocusGain => {
                self.tune.locus_gain = match text {
                    "overall" | "overall K" | "k" => LocusGain::Overall,
                    "kp" => LocusGain::Kp,
                    "ki" => LocusGain::Ki,
                    "kd" => LocusGain::Kd,
                    _ => return Err(format!("{label}: expected overall, kp, ki or kd")),
                };
                self.refresh_tune(false);
                Ok(())
            }
            F::Rule => {
                let r = TuningRule::from_name(text)
                    .ok_or_else(|| format!("{label}: unknown rule `{text}`"))?;
                self.tune.rule = TuningRule::ALL.iter().position(|x| *x == r).unwrap_or(0);
                Ok(())
            }
            F::FingerPreset => {
                let i = self
                    .presets
                    .iter()
                    .position(|p| p.name == text)
                    .ok_or_else(|| format!("{label}: no finger definition named `{text}`"))?;
                self.load_preset(i)
            }
            _ => Err(format!("{label} cannot be typed")),
        }
    }

    fn step_of(&self, id: FieldId) -> Step {
        use FieldId as F;
        match id {
            F::FingerPreset
            | F::Links
            | F::Stiffness
            | F::Mass
            | F::Friction
            | F::Gravity
            | F::TipMass
            | F::Noise
            | F::PreviewInput
            | F::UseFinger => Step::Finger,
            F::Kind
            | F::Low
            | F::High
            | F::Hold
            | F::Duration
            | F::Warmup
            | F::WarmupLevel
            | F::SeedOrRegister
            | F::RunExperiment
            | F::ImportCsv => Step::Experiment,
            F::Save | F::SaveAs | F::Open | F::ExportReport | F::ExportC => Step::Report,
            F::RunVerification | F::AdoptRecommended => Step::Verify,
            F::Structure
            | F::MinOrder
            | F::MaxOrder
            | F::NcMode
            | F::Trials
            | F::Detrend
            | F::EstFraction
            | F::RunIdentify => Step::Identify,
            F::AcceptModel => Step::Validate,
            F::SimSpeed | F::SimRun | F::SimRestart | F::SimBaseline | F::SimSweep => {
                Step::Simulate
            }
            _ => Step::Tune,
        }
    }

    /// Why the number field `id` cannot be edited now (None: it can): N without the
    /// filtered derivative, u min / u max without output limits, Tt without back-calculation.
    pub fn inactive_reason(&self, id: FieldId) -> Option<String> {
        use FieldId as F;
        let c = &self.tune.cfg;
        match id {
            F::FilterN if !matches!(c.derivative, Derivative::Filtered { .. }) => Some(format!(
                "{}: only the filtered derivative has a filter, so choose derivative = filtered first",
                labels::FILTER_N
            )),
            F::UMin | F::UMax if c.limits.is_none() => Some(format!(
                "{}: the output is unlimited, so turn output limits on first",
                if id == F::UMin {
                    labels::U_MIN
                } else {
                    labels::U_MAX
                }
            )),
            F::TrackingTime if !matches!(c.anti_windup, AntiWindup::BackCalculation { .. }) => {
                Some(format!(
                    "{}: only back-calculation has a tracking time, so choose anti-windup = back-calculation first",
                    labels::TRACKING_TIME
                ))
            }
            _ => None,
        }
    }

    /// Set one of the controller-structure fields of the Tune step (filter N, dead-band,
    /// output limits, anti-windup, tracking time): checked here with a message naming the
    /// field, then validated, analysed and stored like a gain by [`App::try_controller`].
    /// The gains' method is kept: these fields do not change the gains (as the extra
    /// integrator and the derivative form do not).
    fn set_structure(&mut self, id: FieldId, label: &str, text: &str) -> Result<(), String> {
        use FieldId as F;
        if let Some(msg) = self.inactive_reason(id) {
            return Err(msg);
        }
        let mut cfg = self.tune.cfg.clone();
        match id {
            F::FilterN => {
                let v = parse_number(label, text)?;
                if v <= 0.0 {
                    return Err(format!("{label}: expected a number > 0, found {text}"));
                }
                cfg.derivative = Derivative::Filtered { n: v };
            }
            F::DeadBand => {
                let v = parse_number(label, text)?;
                if v < 0.0 {
                    return Err(format!(
                        "{label}: expected a number ≥ 0 (0 = off), found {text}"
                    ));
                }
                cfg.dead_band = v;
            }
            F::OutputLimits => {
                let on = parse_on_off(label, text)?;
                cfg.limits = match (on, cfg.limits) {
                    (false, _) => None,
                    (true, Some(l)) => Some(l),
                    (true, None) => Some(
                        self.session
                            .finger
                            .definition
                            .input_range()
                            .filter(|(lo, hi)| lo.is_finite() && hi.is_finite() && lo < hi)
                            .unwrap_or(DEFAULT_LIMITS),
                    ),
                };
            }
            F::UMin | F::UMax => {
                let v = parse_number(label, text)?;
                let (lo, hi) = cfg.limits.unwrap_or(DEFAULT_LIMITS);
                let (lo, hi) = if id == F::UMin {
                    if v >= hi {
                        return Err(format!(
                            "{label}: expected a number below {} ({hi}), found {text}",
                            labels::U_MAX
                        ));
                    }
                    (v, hi)
                } else {
                    if v <= lo {
                        return Err(format!(
                            "{label}: expected a number above {} ({lo}), found {text}",
                            labels::U_MIN
                        ));
                    }
                    (lo, v)
                };
                cfg.limits = Some((lo, hi));
            }
            F::AntiWindupMode => {
                cfg.anti_windup = match text.trim() {
                    "none" | "off" => AntiWindup::None,
                    "clamping" => AntiWindup::Clamping,
                    "back-calculation" | "back-calc" | "backcalculation" | "back_calculation" => {
                        match cfg.anti_windup {
                            AntiWindup::BackCalculation { tt } => {
                                AntiWindup::BackCalculation { tt }
                            }
                            _ => AntiWindup::BackCalculation {
                                tt: default_tracking_time(&cfg),
                            },
                        }
                    }
                    _ => {
                        return Err(format!(
                            "{label}: expected none, clamping or back-calculation, found `{text}`"
                        ));
                    }
                };
            }
            F::TrackingTime => {
                let v = parse_number(label, text)?;
                if v <= 0.0 {
                    return Err(format!("{label}: expected a time > 0 s, found {text}"));
                }
                cfg.anti_windup = AntiWindup::BackCalculation { tt: v };
            }
            _ => return Err(format!("{label} cannot be typed")),
        }
        self.try_controller(cfg, false)?;
        // Limits, anti-windup and the dead-band are the nonlinear parts: the loop analysis
        // is of C(z), which they leave alone; the Simulate step runs them.
        if id == F::FilterN {
            return Ok(());
        }
        let c = &self.tune.cfg;
        if matches!(id, F::AntiWindupMode | F::OutputLimits)
            && c.anti_windup != AntiWindup::None
            && c.limits.is_none()
        {
            self.say(
                Level::Warn,
                "anti-windup acts only while the output is limited: turn output limits on",
            );
        } else {
            let shown = self
                .fields(Step::Tune)
                .into_iter()
                .find(|f| f.id == id)
                .map(|f| f.value)
                .unwrap_or_default();
            self.say(
                Level::Info,
                format!(
                    "{label} = {shown}: acts in the simulation (step 7); the loop analysis is of the linear loop"
                ),
            );
        }
        Ok(())
    }

    fn try_design(&mut self, d: crate::experiment::PrbsDesign, label: &str) -> Result<(), String> {
        d.validate().map_err(|e| format!("{label}: {e}"))?;
        self.session.experiment.design = d;
        self.design_changed();
        Ok(())
    }

    fn try_controller(
        &mut self,
        cfg: crate::control::PidConfig,
        ultimate_too: bool,
    ) -> Result<(), String> {
        cfg.validate().map_err(|e| e.to_string())?;
        self.tune.cfg = cfg;
        self.refresh_tune(ultimate_too);
        self.invalidate_from(Step::Tune);
        Ok(())
    }

    /// Move the design along the root locus to the varied gain `k` (see
    /// [`super::Action::SetLocusGain`]).
    pub(crate) fn set_locus_gain(&mut self, k: f64) -> Result<(), String> {
        if self.session.identification.model.is_none() {
            return Err("no model to tune on yet".into());
        }
        if !k.is_finite() || k < 0.0 {
            return Err(format!("root locus: the gain must be ≥ 0, found {k}"));
        }
        let mut cfg = self.tune.cfg.clone();
        match self.tune.locus_gain {
            LocusGain::Overall => {
                cfg.kp *= k;
                cfg.ki *= k;
                cfg.kd *= k;
            }
            LocusGain::Kp => cfg.kp = k,
            LocusGain::Ki => cfg.ki = k,
            LocusGain::Kd => cfg.kd = k,
        }
        let before = std::mem::replace(&mut self.tune.method, "manual".into());
        if let Err(e) = self.try_controller(cfg, false) {
            self.tune.method = before;
            return Err(e);
        }
        let c = &self.tune.cfg;
        self.say(
            Level::Info,
            format!(
                "from the root locus: kp {:.4}, ki {:.4}, kd {:.5}",
                c.kp, c.ki, c.kd
            ),
        );
        Ok(())
    }

    /// Apply the selected tuning rule to the ultimate point.
    pub(crate) fn apply_rule(&mut self) -> Result<(), String> {
        let rule = TuningRule::ALL
            .get(self.tune.rule)
            .copied()
            .unwrap_or(TuningRule::ZnPid);
        let up = self.tune_view.as_ref().and_then(|v| v.ultimate);
        // The one rule step of softpid (`softpid tune` and the session pipeline use it too).
        let g: Gains =
            crate::control::design::rule_gains(up.as_ref(), rule, self.tune.cfg.extra_integrator)
                .map_err(|e| e.to_string())?;
        // rule_gains succeeded, so the ultimate point and its period exist.
        let (ku, pu) = up.map_or((0.0, 0.0), |u| (u.ku, u.pu.unwrap_or_default()));
        let mut cfg = self.tune.cfg.clone();
        cfg.kp = g.kp;
        cfg.ki = g.ki;
        cfg.kd = g.kd;
        let before = std::mem::replace(&mut self.tune.method, rule.name().into());
        if let Err(e) = self.try_controller(cfg, false) {
            self.tune.method = before;
            return Err(e);
        }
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

    /// Enter on the selected field.
    pub(crate) fn activate(&mut self) {
        use FieldId as F;
        if self.step == Step::Identify {
            let i = self.selected[Step::Identify.index()];
            let start = self.identify_rows_start();
            if i >= start {
                let n = self
                    .session
                    .identification
                    .order_table
                    .as_ref()
                    .and_then(|t| t.rows.get(i - start))
                    .map(|r| r.n);
                if let Some(n) = n {
                    self.choose_order(n);
                }
                return;
            }
        }
        if self.step == Step::Verify
            && self.selected[Step::Verify.index()] >= self.verify_rows_start()
        {
            if let Some(i) = self.selected_candidate() {
                self.adopt_candidate(Some(i));
            }
            return;
        }
        let Some(f) = self.selected_field() else {
            return;
        };
        match f.kind {
            FieldKind::Number => {
                if let Some(msg) = self.inactive_reason(f.id) {
                    self.say(Level::Error, msg);
                    return;
                }
                self.prompt = Some(Prompt {
                    target: PromptTarget::Field(f.id),
                    title: format!("{} =", f.label),
                    buffer: f.raw,
                });
                return;
            }
            FieldKind::Toggle => {
                self.adjust(f.id, 1, false);
                return;
            }
            FieldKind::Choice if f.id != F::Rule => {
                self.adjust(f.id, 1, false);
                return;
            }
            _ => {}
        }
        let r = match f.id {
            F::UseFinger => {
                if let Some(e) = &self.finger_view.error {
                    Err(format!("the finger has a problem: {e}"))
                } else {
                    self.done[Step::Finger.index()] = true;
                    self.dirty = true;
                    self.step = Step::Experiment;
                    self.say(
                        Level::Info,
                        format!("finger `{}` in use", self.session.finger.definition.name),
                    );
                    Ok(())
                }
            }
            F::RunExperiment => {
                self.run_experiment();
                Ok(())
            }
            F::ImportCsv => {
                self.prompt = Some(Prompt {
                    target: PromptTarget::ImportCsv,
                    title: "import dataset CSV (path):".into(),
                    buffer: String::new(),
                });
                Ok(())
            }
            F::Rule => self.apply_rule(),
            F::RunIdentify => {
                self.run_identify();
                Ok(())
            }
            F::SimRun => {
                if self.job(super::JobKind::Simulate).is_some() {
                    self.sim.paused = !self.sim.paused;
                    self.sim_control();
                } else {
                    self.start_simulation();
                }
                Ok(())
            }
            F::SimRestart => {
                self.sim.paused = false;
                self.start_simulation();
                Ok(())
            }
            F::SimSweep => {
                self.start_sweep();
                Ok(())
            }
            F::AcceptModel => {
                self.complete(Step::Validate);
                self.step = Step::Tune;
                self.say(Level::Info, "model accepted");
                Ok(())
            }
            F::Optimise => {
                self.run_optimiser();
                Ok(())
            }
            F::RunVerification => {
                self.run_verification();
                Ok(())
            }
            F::AdoptRecommended => {
                if self.session.verification.result.is_none() {
                    Err("no candidate table yet: Run verification first".into())
                } else {
                    self.adopt_candidate(None);
                    Ok(())
                }
            }
            F::AcceptController => match &self.tune_view {
                Some(v) if v.analysis.as_ref().is_some_and(|a| a.stable) => {
                    self.done[Step::Tune.index()] = true;
                    self.dirty = true;
                    self.step = Step::Verify;
                    self.say(
                        Level::Info,
                        "controller accepted: now verify it and the candidate designs on the finger",
                    );
                    Ok(())
                }
                _ => Err("the closed loop is not stable: change the gains first".into()),
            },
            F::Save => {
                self.save();
                Ok(())
            }
            F::SaveAs => {
                self.prompt_save_as();
                Ok(())
            }
            F::Open => {
                self.prompt_open();
                Ok(())
            }
            F::ExportReport => {
                self.prompt = Some(Prompt {
                    target: PromptTarget::ExportReport,
                    title: "export the report into folder:".into(),
                    buffer: "report".into(),
                });
                Ok(())
            }
            F::ExportC => {
                if self.session.controller.result.is_none() {
                    Err("no controller yet: tune one in step 5".into())
                } else {
                    self.prompt = Some(Prompt {
                        target: PromptTarget::ExportC,
                        title: "export the C controller to file:".into(),
                        buffer: "softpid_controller.c".into(),
                    });
                    Ok(())
                }
            }
            _ => Ok(()),
        };
        if let Err(msg) = r {
            self.say(Level::Error, msg);
        }
    }
}
