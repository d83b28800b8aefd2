//! The Finger step: pick a finger definition (the built-in SoMo finger or a TOML file of
//! `assets/fingers/`), edit its parameters, and see the chain at rest and at an input, its
//! static map (ΔR in cm at equilibrium against u) and modal frequencies (Hz).
//!
//! Finger fields are in the definition's simulation units (SoMo's, world scale X; see README
//! "Fingers"): stiffness and friction per joint (one value for all joints, or a list of one
//! per joint typed as `0.3, 0.4, …`; the mean is shown for a list, and ←/→ scale the whole
//! list), masses in kg, noise std in cm. An edit goes through `FingerDef::set` (the same
//! validation as a TOML file), then every later step is stale. Its refusals are reworded for
//! the screen: the field is named by its label (`friction`, not `joints.friction`) and the
//! sentence says what the field takes, never the CLI's `--set` wording.

use std::path::PathBuf;

use super::fields::{Bounds, FieldDef, FieldId, Number};
use super::{App, AppError, Level, Step, geometry};
use crate::plant::chain::Chain;
use crate::plant::{FingerDef, FingerError, PerJoint};

/// One finger definition the Finger step offers.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// Display name (file stem).
    pub name: String,
    /// Source file, None for the built-in default.
    pub path: Option<PathBuf>,
}

/// The Finger step's derived view.
#[derive(Debug, Clone, Default)]
pub struct FingerView {
    /// Chain points at rest (u = 0), cm.
    pub rest: Vec<(f64, f64)>,
    /// Chain points at the preview input, cm.
    pub at_input: Vec<(f64, f64)>,
    /// Static map: (u, ΔR at equilibrium in cm).
    pub static_map: Vec<(f64, f64)>,
    /// Modal frequencies at the preview input, Hz.
    pub modes_hz: Vec<f64>,
    /// ΔR at the preview input, cm.
    pub delta_r_at_input: Option<f64>,
    /// Why the preview could not be computed.
    pub error: Option<String>,
    /// The session's input range and where it comes from, in words.
    pub range: String,
    /// What the range reaches at the operating point: the band and whether the thesis ramp
    /// fits it (or the input it needs and the u₀ that centres it).
    pub reach: Option<String>,
    /// The same in three short lines for a narrow pane ("range 0–40 (finger)", "reach ΔR
    /// −0.010…1.791 cm", "ramp fits" or "ramp needs u ≈ 43.1: u₀ 12.3").
    pub short: Vec<String>,
}

/// Finger-step view settings (the definition itself is in the session).
#[derive(Debug, Clone)]
pub struct FingerSettings {
    /// Index into [`App::presets`] of the definition last loaded.
    pub preset: usize,
    /// Input at which the chain is drawn, actuation units.
    pub preview_u: f64,
    /// The definition's input range as last seen: when an edit changes it, the working
    /// controller's limits follow.
    pub range: Option<(f64, f64)>,
}

impl FieldId {
    /// Finger definition file.
    pub const FINGER_PRESET: FieldId = FieldId::new("finger.preset");
    /// Number of links N.
    pub const LINKS: FieldId = FieldId::new("finger.links");
    /// Joint stiffness (same at every joint).
    pub const STIFFNESS: FieldId = FieldId::new("finger.stiffness");
    /// Mass per link, kg.
    pub const MASS: FieldId = FieldId::new("finger.mass");
    /// Dry-friction bound per joint.
    pub const FRICTION: FieldId = FieldId::new("finger.friction");
    /// Gravity (sim units).
    pub const GRAVITY: FieldId = FieldId::new("finger.gravity");
    /// Tip mass, kg.
    pub const TIP_MASS: FieldId = FieldId::new("finger.tip_mass");
    /// Measurement noise std, cm.
    pub const NOISE: FieldId = FieldId::new("finger.noise");
    /// Input at which the chain is drawn.
    pub const PREVIEW_INPUT: FieldId = FieldId::new("finger.preview_u");
    /// Button: accept the finger.
    pub const USE_FINGER: FieldId = FieldId::new("finger.use");
    /// Where the experiment and the simulation run: this finger or an external plant.
    pub const PLANT: FieldId = FieldId::new("finger.plant");
}

/// Labels of the Finger step's fields (also how their refusals name them).
const LINKS_LABEL: &str = "links N";
const STIFFNESS_LABEL: &str = "stiffness k";
const MASS_LABEL: &str = "link mass";
const FRICTION_LABEL: &str = "friction";
const GRAVITY_LABEL: &str = "gravity";
const TIP_MASS_LABEL: &str = "tip mass";
const NOISE_LABEL: &str = "noise std";

/// The definition's keys the Finger step edits, with their labels.
const KEYS: &[(&str, &str)] = &[
    ("links.count", LINKS_LABEL),
    ("joints.stiffness", STIFFNESS_LABEL),
    ("links.mass", MASS_LABEL),
    ("joints.friction", FRICTION_LABEL),
    ("environment.gravity", GRAVITY_LABEL),
    ("tip.mass", TIP_MASS_LABEL),
    ("measurement.noise_std", NOISE_LABEL),
];

/// How a refusal names the definition's `key`: its label when the step shows it, else the
/// key as the definition file spells it.
fn name_of_key(key: &str) -> String {
    KEYS.iter().find(|(k, _)| *k == key).map_or_else(
        || format!("`{key}` of the definition"),
        |(_, l)| (*l).to_string(),
    )
}

fn per_joint(p: &PerJoint) -> f64 {
    match p {
        PerJoint::All(v) => *v,
        PerJoint::Each(v) => v.iter().sum::<f64>() / v.len().max(1) as f64,
    }
}

/// The per-joint value as typed text: one number, or the list `a, b, …`.
fn per_joint_text(p: &PerJoint) -> String {
    match p {
        PerJoint::All(v) => format!("{v}"),
        PerJoint::Each(v) => v
            .iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A per-joint value as a TOML value.
fn per_joint_toml(values: &[f64]) -> String {
    match values {
        [v] => format!("{v:?}"),
        _ => format!(
            "[{}]",
            values
                .iter()
                .map(|v| format!("{v:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A finger refusal reworded for the field that edits `key`: the definition's dotted names
/// become the labels the screen shows (the caller's field adds its own label in front).
fn refusal(e: FingerError, key: &str, def: &FingerDef) -> AppError {
    match e {
        FingerError::Field { field, msg, .. } => {
            let (base, joint) = match field.split_once('[') {
                Some((b, rest)) => (
                    b.to_string(),
                    rest.trim_end_matches(']').parse::<usize>().ok(),
                ),
                None => (field.clone(), None),
            };
            let is_list = |k: &str| {
                let j = &def.joints;
                let p = match k {
                    "joints.stiffness" => &j.stiffness,
                    "joints.friction" => &j.friction,
                    "joints.neutral_angle" => &j.neutral_angle,
                    "joints.viscous_damping" => &j.viscous_damping,
                    _ => return false,
                };
                matches!(p, PerJoint::Each(_))
            };
            let at = match joint {
                Some(i) if is_list(&base) => format!(" at joint {}", i + 1),
                _ => String::new(),
            };
            if base == key {
                AppError::rejected(format!("{msg}{at}"))
            } else {
                AppError::rejected(format!("{}{at}: {msg}", name_of_key(&base)))
            }
        }
        FingerError::Override { msg, .. } => AppError::rejected(msg),
        e => AppError::from(e),
    }
}

/// Set one key of the finger definition (`FingerDef::set`, the TOML file's validation) to a
/// TOML value; refusals are worded for the screen.
fn set_key(app: &mut App, key: &str, value: String) -> Result<(), AppError> {
    let mut def = app.session.finger.definition.clone();
    if let Err(e) = def.set(key, &value) {
        return Err(refusal(e, key, &def));
    }
    app.session.finger.definition = def;
    app.finger_changed();
    app.say(Level::Info, format!("{} = {value}", name_of_key(key)));
    Ok(())
}

/// Store a per-joint value (one for every joint, or one per joint); the status line shows
/// it as typed (`friction = 0.1, 0.2, …`).
fn set_per_joint(app: &mut App, key: &str, values: &[f64]) -> Result<(), AppError> {
    set_key(app, key, per_joint_toml(values))?;
    let shown = values
        .iter()
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(", ");
    app.say(Level::Info, format!("{} = {shown}", name_of_key(key)));
    Ok(())
}

/// ←/→ on a per-joint value (`joints.stiffness` or `joints.friction`): one value is set; a
/// list is scaled to the new mean, so it keeps its shape.
fn step_per_joint(app: &mut App, key: &str, v: f64) -> Result<(), AppError> {
    let j = &app.session.finger.definition.joints;
    let cur = if key == "joints.stiffness" {
        &j.stiffness
    } else {
        &j.friction
    };
    let mean = per_joint(cur);
    let values = match cur {
        PerJoint::Each(list) if mean != 0.0 => list.iter().map(|x| x * v / mean).collect(),
        _ => vec![v],
    };
    set_per_joint(app, key, &values)
}

/// Typed text of a per-joint field: one value for every joint, or a list of one per joint
/// (`0.3, 0.4, …`, brackets optional), each within `bounds`.
fn type_per_joint(app: &mut App, key: &str, text: &str, bounds: Bounds) -> Result<(), AppError> {
    let n = app.session.finger.definition.links.count;
    let allowed = format!("give one value for every joint or a list of {n} values");
    let t = text.trim();
    let inner = t
        .strip_prefix('[')
        .and_then(|x| x.strip_suffix(']'))
        .unwrap_or(t);
    let items: Vec<&str> = inner
        .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .collect();
    if items.is_empty() {
        return Err(AppError::rejected(format!("no value given; {allowed}")));
    }
    let mut values = Vec::with_capacity(items.len());
    for it in &items {
        let v: f64 = it
            .parse()
            .map_err(|_| AppError::rejected(format!("`{it}` is not a number; {allowed}")))?;
        if !v.is_finite() {
            return Err(AppError::rejected(format!(
                "`{it}` is not a finite number; {allowed}"
            )));
        }
        values.push(v);
    }
    if values.len() != 1 && values.len() != n {
        return Err(AppError::rejected(format!(
            "{} values for {n} joints; {allowed}",
            values.len()
        )));
    }
    for (i, v) in values.iter().enumerate() {
        if !bounds.admits(*v) {
            let at = if values.len() == 1 {
                String::new()
            } else {
                format!(" at joint {}", i + 1)
            };
            return Err(AppError::rejected(format!(
                "expected {}, found {v}{at}",
                bounds.describe()
            )));
        }
    }
    set_per_joint(app, key, &values)
}

/// The bounds of the stiffness and friction fields (also checked per joint of a list).
const STIFFNESS_BOUNDS: Bounds = Bounds::above(0.0);
const FRICTION_BOUNDS: Bounds = Bounds::at_least(0.0);

/// The number of links: refused first when a per-joint list would no longer fit.
fn set_links(app: &mut App, n: usize) -> Result<(), AppError> {
    let j = &app.session.finger.definition.joints;
    for (key, p) in [
        ("joints.stiffness", &j.stiffness),
        ("joints.friction", &j.friction),
        ("joints.neutral_angle", &j.neutral_angle),
        ("joints.viscous_damping", &j.viscous_damping),
    ] {
        if let PerJoint::Each(list) = p
            && list.len() != n
        {
            return Err(AppError::rejected(format!(
                "{} is a list of {} values, one per joint; give it one value or a list of {n} first",
                name_of_key(key),
                list.len()
            )));
        }
    }
    set_key(app, "links.count", format!("{n}"))
}

/// The Finger step's fields.
pub(super) static FIELDS: &[FieldDef] = &[
    FieldDef::choice(
        FieldId::FINGER_PRESET,
        "definition",
        super::fields::Choice::new(
            |a| a.presets.iter().map(|p| p.name.clone()).collect(),
            |a| a.finger.preset,
            App::load_preset,
        ),
    ),
    FieldDef::number(
        FieldId::LINKS,
        LINKS_LABEL,
        Number::new(
            |a| Some(a.session.finger.definition.links.count as f64),
            |a, v| set_links(a, v as usize),
        )
        .bounds(Bounds::whole(1.0, 200.0))
        .linear(1.0, 5.0)
        .prec(0),
    ),
    FieldDef::number(
        FieldId::STIFFNESS,
        STIFFNESS_LABEL,
        Number::new(
            |a| Some(per_joint(&a.session.finger.definition.joints.stiffness)),
            |a, v| step_per_joint(a, "joints.stiffness", v),
        )
        .text(
            |a, t| type_per_joint(a, "joints.stiffness", t, STIFFNESS_BOUNDS),
            |a| {
                Some(per_joint_text(
                    &a.session.finger.definition.joints.stiffness,
                ))
            },
        )
        .bounds(STIFFNESS_BOUNDS)
        .relative(1.0)
        .prec(3),
    ),
    FieldDef::number(
        FieldId::MASS,
        MASS_LABEL,
        Number::new(
            |a| Some(a.session.finger.definition.links.mass),
            |a, v| set_key(a, "links.mass", format!("{v:?}")),
        )
        .bounds(Bounds::above(0.0))
        .relative(0.001)
        .prec(4)
        .unit("kg"),
    ),
    FieldDef::number(
        FieldId::FRICTION,
        FRICTION_LABEL,
        Number::new(
            |a| Some(per_joint(&a.session.finger.definition.joints.friction)),
            |a, v| step_per_joint(a, "joints.friction", v),
        )
        .text(
            |a, t| type_per_joint(a, "joints.friction", t, FRICTION_BOUNDS),
            |a| Some(per_joint_text(&a.session.finger.definition.joints.friction)),
        )
        .bounds(FRICTION_BOUNDS)
        .relative(0.01)
        .prec(3),
    ),
    FieldDef::number(
        FieldId::GRAVITY,
        GRAVITY_LABEL,
        Number::new(
            |a| Some(a.session.finger.definition.environment.gravity),
            |a, v| set_key(a, "environment.gravity", format!("{v:?}")),
        )
        .bounds(Bounds::at_least(0.0))
        .relative(1.0),
    ),
    FieldDef::number(
        FieldId::TIP_MASS,
        TIP_MASS_LABEL,
        Number::new(
            |a| Some(a.session.finger.definition.tip.mass),
            |a, v| set_key(a, "tip.mass", format!("{v:?}")),
        )
        .bounds(Bounds::at_least(0.0))
        .relative(0.001)
        .prec(4)
        .unit("kg"),
    ),
    FieldDef::number(
        FieldId::NOISE,
        NOISE_LABEL,
        Number::new(
            |a| Some(a.session.finger.definition.measurement.noise_std),
            |a, v| set_key(a, "measurement.noise_std", format!("{v:?}")),
        )
        .bounds(Bounds::at_least(0.0))
        .relative(0.0005)
        .prec(4)
        .unit("cm"),
    ),
    FieldDef::number(
        FieldId::PREVIEW_INPUT,
        "drawn at u",
        Number::new(
            |a| Some(a.finger.preview_u),
            |a, v| {
                a.finger.preview_u = v;
                a.refresh_finger();
                Ok(())
            },
        )
        .linear(0.5, 5.0),
    ),
    FieldDef::choice(
        FieldId::PLANT,
        "plant",
        super::fields::Choice::new(
            |a| {
                vec![
                    "this finger (simulated)".to_string(),
                    match &a.session.finger.plant {
                        Some(cmd) => format!("external: {cmd}"),
                        None => "external plant (command)".to_string(),
                    },
                ]
            },
            |a| usize::from(a.session.finger.plant.is_some()),
            App::choose_plant,
        )
        .on_enter(|a| {
            let i = usize::from(a.session.finger.plant.is_none());
            App::choose_plant(a, i)
        }),
    ),
    FieldDef::button(FieldId::USE_FINGER, "[ Use this finger ]", |a| {
        if let Some(e) = &a.finger_view.error {
            return Err(AppError::rejected(format!("the finger has a problem: {e}")));
        }
        a.done[Step::Finger.index()] = true;
        a.dirty = true;
        a.step = Step::Experiment;
        let name = a.session.finger.definition.name.clone();
        a.say(Level::Info, format!("finger `{name}` in use"));
        Ok(())
    }),
];

/// The command the external-plant prompt offers when none was given yet: the PyBullet
/// adapter shipped in `examples/plants/` (docs/architecture.md §3.11).
pub const DEFAULT_PLANT_COMMAND: &str = "python3 examples/plants/pybullet_finger.py";

impl App {
    /// Choose where the experiment and the simulation run: 0 this finger (simulated), 1 an
    /// external plant (opens the prompt for its command).
    fn choose_plant(&mut self, i: usize) -> Result<(), AppError> {
        if i == 0 {
            if self.session.finger.plant.take().is_some() {
                self.plant_changed();
            }
            self.say(Level::Info, "plant: this finger, simulated");
            return Ok(());
        }
        let current = self
            .session
            .finger
            .plant
            .clone()
            .unwrap_or_else(|| DEFAULT_PLANT_COMMAND.to_string());
        self.prompt = Some(super::Prompt::new(
            super::PromptTarget::PlantCommand,
            "external plant command (plant protocol; empty: this finger):",
            &current,
        ));
        Ok(())
    }

    /// Store the external plant's command (`exec:` optional; empty: this finger), checked to
    /// split like a shell line. The plant is started only when a job runs on it.
    pub(crate) fn set_plant_command(&mut self, text: &str) {
        let t = text.trim();
        if t.is_empty() {
            let _ = self.choose_plant(0);
            return;
        }
        match crate::external::PlantCommand::parse(t) {
            Ok(cmd) => {
                self.session.finger.plant = Some(cmd.line.clone());
                self.plant_changed();
                self.say(
                    Level::Info,
                    format!(
                        "plant: external `{}`; the experiment and Simulate run on it, the candidates qualify on this finger",
                        cmd.line
                    ),
                );
            }
            Err(e) => self.say(Level::Error, format!("plant command: {e}")),
        }
    }

    /// The plant changed: the simulation ran on the other plant, so Simulate is to be run
    /// again; the dataset, the model and the controller stay (the dataset names the plant it
    /// came from: run the experiment again to measure on this one).
    fn plant_changed(&mut self) {
        self.invalidate_from(Step::Simulate);
    }

    /// Load finger definition `i` of [`App::presets`].
    fn load_preset(&mut self, i: usize) -> Result<(), AppError> {
        let Some(p) = self.presets.get(i).cloned() else {
            return Err(AppError::rejected("no such finger definition"));
        };
        let def = match &p.path {
            None => FingerDef::default_finger(),
            Some(path) => FingerDef::load(path)?,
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

    /// The finger changed: previews recomputed, every step stale.
    pub(crate) fn finger_changed(&mut self) {
        // A new definition brings its own input range (the one fact, docs/architecture.md §3.12).
        let range = self.session.finger.definition.input_range();
        if range != self.finger.range {
            self.finger.range = range;
            self.session.finger.range_source = crate::session::RangeSource::Finger;
            self.load_range_into_tune();
        }
        self.refresh_finger();
        self.refresh_experiment();
        self.invalidate_from(Step::Finger);
    }

    /// Recompute the finger preview (chain drawings, static map, modes).
    pub(crate) fn refresh_finger(&mut self) {
        let mut v = FingerView::default();
        match Chain::new(&self.session.finger.definition) {
            Ok(chain) => {
                let n = chain.n;
                v.rest = geometry::chain_points(&chain, &vec![0.0; n]);
                match chain.equilibrium(0.0) {
                    Ok(q) => v.rest = geometry::chain_points(&chain, &q),
                    Err(e) => v.error = Some(e.to_string()),
                }
                match chain.equilibrium(self.finger.preview_u) {
                    Ok(q) => {
                        v.at_input = geometry::chain_points(&chain, &q);
                        v.delta_r_at_input = Some(chain.delta_r(&q));
                    }
                    Err(e) => v.error = Some(e.to_string()),
                }
                let (lo, hi) = self.session.finger.definition.map_range();
                for i in 0..=20 {
                    let u = lo + (hi - lo) * i as f64 / 20.0;
                    if let Ok(q) = chain.equilibrium(u) {
                        v.static_map.push((u, chain.delta_r(&q)));
                    }
                }
                match chain.modal_frequencies_hz(self.finger.preview_u) {
                    Ok(f) => v.modes_hz = f,
                    Err(e) => v.error = Some(e.to_string()),
                }
            }
            Err(e) => v.error = Some(e.to_string()),
        }
        v.range = self.session.finger.range_words();
        if let Some(c) = &self.session.finger.calibration {
            v.range = format!("{}; {}", v.range, c.summary());
        }
        let setup = crate::session::pipeline::finger_setup(&self.session);
        v.reach = reach_words(&setup);
        v.short = short_reach(&self.session.finger, &setup);
        self.finger_view = v;
    }
}

/// The reachable band at `setup`'s u₀ and whether the thesis ramp fits it, in words (`None`
/// without an input range).
pub fn reach_words(setup: &crate::sim::FingerSetup) -> Option<String> {
    let band = match setup.band() {
        Ok(Some(b)) => b,
        Ok(None) => return None,
        Err(e) => return Some(format!("reach not computed: {e}")),
    };
    let what = format!(
        "the thesis ramp from u₀ = {}",
        crate::sim::reach::short(setup.u0)
    );
    Some(
        match setup
            .thesis_scenario()
            .and_then(|sc| setup.check_reach(&sc, &what))
        {
            Ok(Ok(())) => format!("{}; {what} fits", band.describe()),
            Ok(Err(u)) => u.to_string(),
            Err(e) => format!("reach not computed: {e}"),
        },
    )
}

/// [`FingerView::short`]: the range, the band and the ramp in three short lines.
fn short_reach(step: &crate::session::FingerStep, setup: &crate::sim::FingerSetup) -> Vec<String> {
    use crate::session::RangeSource;
    use crate::sim::reach::{cm, range_text};
    let Some(r) = step.definition.input_range() else {
        return vec!["no input range".into()];
    };
    let from = match step.range_source {
        RangeSource::Finger => "finger",
        RangeSource::Plant { .. } => "plant",
        RangeSource::Migrated => "default",
    };
    let mut out = vec![format!("range {} ({from})", range_text(r))];
    if step.calibration.is_some() {
        out.insert(0, "twin: calibrated".into());
    }
    if let Ok(Some(band)) = setup.band() {
        out.push(format!("reach ΔR {}…{} cm", cm(band.r_lo), cm(band.r_hi)));
        let fits = setup
            .thesis_scenario()
            .and_then(|sc| setup.check_reach(&sc, "the thesis ramp"));
        out.push(match fits {
            Ok(Ok(())) => "ramp fits".into(),
            Ok(Err(u)) => match (u.needs_u, u.centre_u0) {
                (Some(n), Some(c)) => format!("ramp needs u ≈ {n:.1}: u₀ {c:.1}"),
                (Some(n), None) => format!("ramp needs u ≈ {n:.1}"),
                _ => "ramp out of reach".into(),
            },
            Err(_) => "ramp not checked".into(),
        });
    }
    out
}
