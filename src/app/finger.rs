//! The Finger step: pick a finger definition (the built-in SoMo finger or a TOML file of
//! `assets/fingers/`), edit its parameters, and see the chain at rest and at an input, its
//! static map (ΔR in cm at equilibrium against u) and modal frequencies (Hz).
//!
//! Finger fields are in the definition's simulation units (SoMo's, world scale X; see README
//! "Fingers"): stiffness and friction per joint (one value for all joints; the mean is shown
//! for per-joint lists), masses in kg, noise std in cm. An edit goes through
//! `FingerDef::set` (the same validation as a TOML file), then every later step is stale.

use std::path::PathBuf;

use super::fields::{Bounds, FieldDef, FieldId, Number};
use super::{App, AppError, Level, Step, geometry};
use crate::plant::chain::Chain;
use crate::plant::{FingerDef, PerJoint};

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
}

/// Finger-step view settings (the definition itself is in the session).
#[derive(Debug, Clone)]
pub struct FingerSettings {
    /// Index into [`App::presets`] of the definition last loaded.
    pub preset: usize,
    /// Input at which the chain is drawn, actuation units.
    pub preview_u: f64,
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
}

fn per_joint(p: &PerJoint) -> f64 {
    match p {
        PerJoint::All(v) => *v,
        PerJoint::Each(v) => v.iter().sum::<f64>() / v.len().max(1) as f64,
    }
}

/// Set one key of the finger definition (`FingerDef::set`, the TOML file's validation).
fn set_key(app: &mut App, key: &str, value: String) -> Result<(), AppError> {
    let mut def = app.session.finger.definition.clone();
    def.set(key, &value)?;
    app.session.finger.definition = def;
    app.finger_changed();
    app.say(Level::Info, format!("{key} = {value}"));
    Ok(())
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
        "links N",
        Number::new(
            |a| Some(a.session.finger.definition.links.count as f64),
            |a, v| set_key(a, "links.count", format!("{}", v as i64)),
        )
        .bounds(Bounds::whole(1.0, f64::INFINITY))
        .linear(1.0, 5.0)
        .prec(0),
    ),
    FieldDef::number(
        FieldId::STIFFNESS,
        "stiffness k",
        Number::new(
            |a| Some(per_joint(&a.session.finger.definition.joints.stiffness)),
            |a, v| set_key(a, "joints.stiffness", format!("{v:?}")),
        )
        .bounds(Bounds::at_least(0.0))
        .relative(1.0)
        .prec(3),
    ),
    FieldDef::number(
        FieldId::MASS,
        "link mass",
        Number::new(
            |a| Some(a.session.finger.definition.links.mass),
            |a, v| set_key(a, "links.mass", format!("{v:?}")),
        )
        .bounds(Bounds::at_least(0.0))
        .relative(0.001)
        .prec(4)
        .unit("kg"),
    ),
    FieldDef::number(
        FieldId::FRICTION,
        "friction",
        Number::new(
            |a| Some(per_joint(&a.session.finger.definition.joints.friction)),
            |a, v| set_key(a, "joints.friction", format!("{v:?}")),
        )
        .bounds(Bounds::at_least(0.0))
        .relative(0.01)
        .prec(3),
    ),
    FieldDef::number(
        FieldId::GRAVITY,
        "gravity",
        Number::new(
            |a| Some(a.session.finger.definition.environment.gravity),
            |a, v| set_key(a, "environment.gravity", format!("{v:?}")),
        )
        .bounds(Bounds::at_least(0.0))
        .relative(1.0),
    ),
    FieldDef::number(
        FieldId::TIP_MASS,
        "tip mass",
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
        "noise std",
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

impl App {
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
        self.finger_view = v;
    }
}
