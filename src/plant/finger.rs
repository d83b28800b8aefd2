//! Finger definitions: the TOML files in `assets/fingers/`, their validation and overrides.
//!
//! Units are SoMo's simulation units (world scale X, default 20): lengths × X (0.2 = 1 cm),
//! gravity × X, torques and stiffnesses × X², masses in kg unscaled, angles in rad, time in s.
//! ΔR and tip positions are reported in real cm (`sim length · 100 / X`).
//!
//! Geometry (as SoMo builds a planar actuator on PyBullet, `tests/data/reference/README.md`):
//! joint i (i = 1..N) sits at (i − ½)·h from the base face; links 1..N−1 are full boxes of
//! height h with their centre of mass midway between joints; the last link is a half-height
//! box (`last_link = "half"`) that still carries the full link mass, its centre of mass h/4
//! beyond joint N. Link inertias are the collision boxes': I = m(t² + hᵢ²)/12. An optional tip
//! sphere (mass, radius) is welded to the end of the last link and merged into it.

use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The reference SoMo finger, built into the binary (`assets/fingers/somo-finger.toml`).
pub const SOMO_FINGER_TOML: &str = include_str!("../../assets/fingers/somo-finger.toml");

/// Errors loading, overriding or validating a finger definition.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FingerError {
    /// The file could not be read.
    #[error("{file}: cannot read the finger definition: {msg}")]
    Io {
        /// Path as given.
        file: String,
        /// The OS error.
        msg: String,
    },
    /// The TOML is malformed or has unknown/mistyped fields (the message carries the line).
    #[error("{file}: {msg}")]
    Parse {
        /// Path as given (or `<built-in>`).
        file: String,
        /// The parser's message, with line and column.
        msg: String,
    },
    /// A field has an invalid value.
    #[error("{file}: `{field}`: {msg}")]
    Field {
        /// Path as given (or `<built-in>` / `--set`).
        file: String,
        /// Dotted field name, e.g. `links.mass`.
        field: String,
        /// What is wrong, e.g. "expected a positive number, found -1".
        msg: String,
    },
    /// A `--set key=value` override is malformed.
    #[error("--set {key}: {msg}")]
    Override {
        /// The key as given.
        key: String,
        /// What is wrong.
        msg: String,
    },
    /// A numerical operation on the finger failed (e.g. no static equilibrium found).
    #[error("{0}")]
    Numerics(String),
}

/// A value given once for every joint, or one per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PerJoint {
    /// The same value at every joint.
    All(f64),
    /// One value per joint, base first.
    Each(Vec<f64>),
}

impl PerJoint {
    /// The value at joint `i` (0-based); `None` when a list is too short.
    pub fn at(&self, i: usize) -> Option<f64> {
        match self {
            Self::All(v) => Some(*v),
            Self::Each(v) => v.get(i).copied(),
        }
    }

    /// Expand to `n` values (validated lengths assumed).
    pub fn expand(&self, n: usize) -> Vec<f64> {
        (0..n).map(|i| self.at(i).unwrap_or(f64::NAN)).collect()
    }
}

/// Height of the last link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LastLink {
    /// SoMo: a half-height box carrying the full link mass.
    Half,
    /// A full-height box like the others.
    Full,
}

/// Orientation of the finger's base: a name or an angle in degrees from the horizontal,
/// measured in the bending plane (positive = pointing up, i.e. against gravity).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Orientation {
    /// `"horizontal"` (0°, SoMo's horizontal finger: positive q bends up against gravity),
    /// `"up"` (90°) or `"down"` (−90°).
    Named(String),
    /// An angle in degrees.
    Degrees(f64),
}

impl Orientation {
    /// Angle of the base axis from the horizontal, in rad.
    pub fn radians(&self) -> Option<f64> {
        match self {
            Self::Named(s) => match s.as_str() {
                "horizontal" => Some(0.0),
                "up" => Some(std::f64::consts::FRAC_PI_2),
                "down" => Some(-std::f64::consts::FRAC_PI_2),
                _ => None,
            },
            Self::Degrees(d) => d.is_finite().then(|| d.to_radians()),
        }
    }
}

/// Links: count and geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Links {
    /// Number of segments N (≥ 1).
    pub count: usize,
    /// Segment length h = joint spacing (sim units).
    pub length: f64,
    /// Box thickness t in the bending plane (sim units).
    pub thickness: f64,
    /// Box width along the joint axis (sim units; does not enter planar dynamics).
    pub width: f64,
    /// Mass of every link in kg.
    pub mass: f64,
    /// Height of the last link.
    #[serde(default = "default_last_link")]
    pub last_link: LastLink,
    /// Neutral-axis offset d of the ΔR formula (sim units); default t/2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub neutral_axis_offset: Option<f64>,
}

fn default_last_link() -> LastLink {
    LastLink::Half
}

/// Joints: springs and friction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joints {
    /// Torsional stiffness kᵢ (sim torque units per rad).
    pub stiffness: PerJoint,
    /// Spring neutral angle (rad).
    #[serde(default = "zero_per_joint")]
    pub neutral_angle: PerJoint,
    /// Dry (Coulomb) friction bound (sim torque units): SoMo's velocity motors with target 0
    /// and `joint_control_limit_force`.
    #[serde(default = "zero_per_joint")]
    pub friction: PerJoint,
    /// Viscous joint damping (sim torque units per rad/s).
    #[serde(default = "zero_per_joint")]
    pub viscous_damping: PerJoint,
    /// Joint velocity clamp in rad/s (PyBullet's `maxCoordinateVelocity`, 100).
    #[serde(default = "default_velocity_limit")]
    pub velocity_limit: f64,
}

fn zero_per_joint() -> PerJoint {
    PerJoint::All(0.0)
}

fn default_velocity_limit() -> f64 {
    100.0
}

/// Actuation: u enters as the torque `gain · p` at every joint, p the (lagged, saturated) input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Actuation {
    /// Torque per unit input at every joint.
    #[serde(default = "one")]
    pub gain: f64,
    /// Lower input saturation (none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_min: Option<f64>,
    /// Upper input saturation (none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_max: Option<f64>,
    /// Time constant of a first-order pressure lag in s (0 = none).
    #[serde(default)]
    pub lag: f64,
    /// Input dead time in s (valve and tubing; 0 = none): the plant acts on the input
    /// commanded `delay` s earlier (before the first command: the input it rested at).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub delay: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn one() -> f64 {
    1.0
}

impl Default for Actuation {
    fn default() -> Self {
        Self {
            gain: 1.0,
            u_min: None,
            u_max: None,
            lag: 0.0,
            delay: 0.0,
        }
    }
}

/// Environment: gravity, orientation, PyBullet's default damping, external tip force.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// Gravity magnitude (sim units; 9.81 · X).
    pub gravity: f64,
    /// Base orientation.
    #[serde(default = "default_orientation")]
    pub orientation: Orientation,
    /// PyBullet's default link damping (force −m·v·(c₁ + c₁‖v‖), torque −I·ω·(c₂ + c₂‖ω‖)).
    #[serde(default = "yes")]
    pub link_damping: bool,
    /// Linear damping coefficient c₁ (PyBullet 0.04).
    #[serde(default = "default_damping")]
    pub linear_damping: f64,
    /// Angular damping coefficient c₂ (PyBullet 0.04).
    #[serde(default = "default_damping")]
    pub angular_damping: f64,
    /// Constant external force at the tip, `[forward, up]` in the world frame (sim units).
    #[serde(default = "zero2")]
    pub tip_force: [f64; 2],
}

fn default_orientation() -> Orientation {
    Orientation::Named("horizontal".to_string())
}

fn yes() -> bool {
    true
}

fn default_damping() -> f64 {
    0.04
}

fn zero2() -> [f64; 2] {
    [0.0, 0.0]
}

/// How the inertia of the last link carrying the tip sphere is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TipInertia {
    /// As PyBullet computes it for the merged link (URDF_MERGE_FIXED_LINKS without
    /// URDF_USE_INERTIA_FROM_FILE): the inertia of a solid box filling the axis-aligned
    /// bounding box of the box and the sphere, with the merged mass, about the merged centre
    /// of mass. What SoMo simulates.
    Pybullet,
    /// The exact rigid-body sum: box and sphere (0.4·m·r²) with the parallel-axis terms.
    Exact,
}

/// Optional tip: a sphere welded to the end of the last link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tip {
    /// Mass in kg (0 = no tip).
    #[serde(default)]
    pub mass: f64,
    /// Sphere radius (sim units).
    #[serde(default = "default_tip_radius")]
    pub radius: f64,
    /// Inertia model of the merged last link.
    #[serde(default = "default_tip_inertia")]
    pub inertia: TipInertia,
}

fn default_tip_inertia() -> TipInertia {
    TipInertia::Pybullet
}

fn default_tip_radius() -> f64 {
    0.15
}

impl Default for Tip {
    fn default() -> Self {
        Self {
            mass: 0.0,
            radius: default_tip_radius(),
            inertia: TipInertia::Pybullet,
        }
    }
}

/// Measurement of ΔR.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Standard deviation of additive Gaussian noise on ΔR, in cm (0 = none).
    #[serde(default)]
    pub noise_std: f64,
    /// Seed of the noise generator.
    #[serde(default)]
    pub noise_seed: u64,
}

/// Input range (actuation units) of the static map when the actuator sets none: the
/// PRBS and thesis range of the SoMo finger.
pub const DEFAULT_MAP_RANGE: (f64, f64) = (0.0, 40.0);

/// A complete finger definition (one TOML file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerDef {
    /// Short name.
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// SoMo world scale X (lengths × X); ΔR in cm = sim length · 100 / X.
    #[serde(default = "default_world_scale")]
    pub world_scale: f64,
    /// Links.
    pub links: Links,
    /// Joints.
    pub joints: Joints,
    /// Actuation.
    #[serde(default)]
    pub actuation: Actuation,
    /// Environment.
    pub environment: Environment,
    /// Optional tip mass.
    #[serde(default)]
    pub tip: Tip,
    /// Measurement noise.
    #[serde(default)]
    pub measurement: Measurement,
}

fn default_world_scale() -> f64 {
    20.0
}

impl Default for FingerDef {
    fn default() -> Self {
        Self::default_finger()
    }
}

impl FingerDef {
    /// The reference SoMo finger (`assets/fingers/somo-finger.toml`, built in).
    pub fn default_finger() -> Self {
        // The built-in file is checked by a unit test; parsing it cannot fail at run time.
        Self::from_toml_str(SOMO_FINGER_TOML, "<built-in somo-finger.toml>")
            .unwrap_or_else(|e| panic!("built-in finger definition is invalid: {e}"))
    }

    /// Parse and validate a definition; `file` names the source in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, FingerError> {
        let def: Self = toml::from_str(text).map_err(|e| FingerError::Parse {
            file: file.to_string(),
            msg: one_line(&e.to_string()),
        })?;
        def.validate(file)?;
        Ok(def)
    }

    /// Load and validate a TOML file.
    pub fn load(path: &Path) -> Result<Self, FingerError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| FingerError::Io {
            file: file.clone(),
            msg: e.to_string(),
        })?;
        Self::from_toml_str(&text, &file)
    }

    /// Serialise to TOML.
    pub fn to_toml_string(&self) -> Result<String, FingerError> {
        toml::to_string(self).map_err(|e| FingerError::Numerics(e.to_string()))
    }

    /// Override one field by its dotted key (`joints.stiffness`, `links.count`,
    /// `environment.orientation`, …) with a TOML value (`200`, `[1, 2]`, `"up"`, `true`).
    /// Bare words that are not TOML values are taken as strings.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), FingerError> {
        let bad = |msg: String| FingerError::Override {
            key: key.to_string(),
            msg,
        };
        let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
            Ok(mut t) => t
                .remove("v")
                .ok_or_else(|| bad("empty value".to_string()))?,
            Err(_) => toml::Value::String(value.to_string()),
        };
        // The untagged values (per-joint numbers, the orientation) are checked here, so the
        // refusal says what they take instead of serde's "did not match any variant".
        let number = |v: &toml::Value| matches!(v, toml::Value::Integer(_) | toml::Value::Float(_));
        let per_joint = matches!(
            key,
            "joints.stiffness"
                | "joints.neutral_angle"
                | "joints.friction"
                | "joints.viscous_damping"
        );
        if per_joint
            && !(number(&parsed) || parsed.as_array().is_some_and(|a| a.iter().all(number)))
        {
            return Err(bad(format!(
                "expected one number for every joint or a list of {} numbers (links.count), found `{value}`",
                self.links.count
            )));
        }
        if key == "environment.orientation" && !(number(&parsed) || parsed.is_str()) {
            return Err(bad(format!(
                "expected \"horizontal\", \"up\", \"down\" or an angle in degrees, found `{value}`"
            )));
        }
        let mut root = toml::Value::try_from(&*self).map_err(|e| bad(format!("internal: {e}")))?;
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(bad(
                "expected a dotted field name such as joints.stiffness".into()
            ));
        }
        let mut node = &mut root;
        for (i, part) in parts.iter().enumerate() {
            let table = node
                .as_table_mut()
                .ok_or_else(|| bad(format!("`{}` is not a table", parts[..i].join("."))))?;
            if i + 1 == parts.len() {
                table.insert((*part).to_string(), parsed.clone());
                break;
            }
            node = table
                .entry((*part).to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        }
        let def: Self = root
            .try_into()
            .map_err(|e: toml::de::Error| bad(plain_serde(&one_line(&e.to_string()))))?;
        def.validate("--set")?;
        *self = def;
        Ok(())
    }

    /// The input range over which the static map is shown and inverted: the actuator's
    /// range when set, else [`DEFAULT_MAP_RANGE`].
    pub fn map_range(&self) -> (f64, f64) {
        self.input_range().unwrap_or(DEFAULT_MAP_RANGE)
    }

    /// The tighter of an input range `own` and another one `other` (docs/architecture.md
    /// §3.12): their intersection, `other` when `own` is absent or they do not overlap. The one
    /// rule by which a controller's limits meet a finger's range and a finger's range meets a
    /// plant's declared one.
    pub fn tighter_range(own: Option<(f64, f64)>, other: (f64, f64)) -> (f64, f64) {
        match own {
            Some((a, b)) if a.max(other.0) < b.min(other.1) => (a.max(other.0), b.min(other.1)),
            _ => other,
        }
    }

    /// Input range of the actuator, when saturation is configured on both sides.
    pub fn input_range(&self) -> Option<(f64, f64)> {
        match (self.actuation.u_min, self.actuation.u_max) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => None,
        }
    }

    /// Neutral-axis offset d used by ΔR (sim units).
    pub fn neutral_axis_offset(&self) -> f64 {
        self.links
            .neutral_axis_offset
            .unwrap_or(self.links.thickness / 2.0)
    }

    /// Check every field; errors name the field.
    pub fn validate(&self, file: &str) -> Result<(), FingerError> {
        let err = |field: &str, msg: String| FingerError::Field {
            file: file.to_string(),
            field: field.to_string(),
            msg,
        };
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(err(field, format!("expected a positive number, found {v}")))
            }
        };
        let nonneg = |field: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(err(field, format!("expected a number ≥ 0, found {v}")))
            }
        };
        let finite = |field: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(err(field, format!("expected a finite number, found {v}")))
            }
        };
        if self.name.trim().is_empty() {
            return Err(err("name", "must not be empty".into()));
        }
        positive("world_scale", self.world_scale)?;
        let n = self.links.count;
        if !(1..=200).contains(&n) {
            return Err(err(
                "links.count",
                format!("expected an integer from 1 to 200, found {n}"),
            ));
        }
        positive("links.length", self.links.length)?;
        positive("links.thickness", self.links.thickness)?;
        positive("links.width", self.links.width)?;
        positive("links.mass", self.links.mass)?;
        if let Some(d) = self.links.neutral_axis_offset {
            nonneg("links.neutral_axis_offset", d)?;
        }
        let per_joint =
            |field: &str, p: &PerJoint, check: &dyn Fn(&str, f64) -> Result<(), FingerError>| {
                if let PerJoint::Each(v) = p
                    && v.len() != n
                {
                    return Err(err(
                        field,
                        format!(
                            "expected one value or a list of {n} (links.count), found {}",
                            v.len()
                        ),
                    ));
                }
                for i in 0..n {
                    let v = p.at(i).unwrap_or(f64::NAN);
                    check(&format!("{field}[{i}]"), v)?;
                }
                Ok(())
            };
        per_joint("joints.stiffness", &self.joints.stiffness, &positive)?;
        per_joint("joints.neutral_angle", &self.joints.neutral_angle, &finite)?;
        per_joint("joints.friction", &self.joints.friction, &nonneg)?;
        per_joint(
            "joints.viscous_damping",
            &self.joints.viscous_damping,
            &nonneg,
        )?;
        positive("joints.velocity_limit", self.joints.velocity_limit)?;
        finite("actuation.gain", self.actuation.gain)?;
        if let Some(v) = self.actuation.u_min {
            finite("actuation.u_min", v)?;
        }
        if let Some(v) = self.actuation.u_max {
            finite("actuation.u_max", v)?;
        }
        if let (Some(a), Some(b)) = (self.actuation.u_min, self.actuation.u_max)
            && a >= b
        {
            return Err(err(
                "actuation.u_max",
                format!("must be greater than actuation.u_min ({a}), found {b}"),
            ));
        }
        nonneg("actuation.lag", self.actuation.lag)?;
        nonneg("actuation.delay", self.actuation.delay)?;
        nonneg("environment.gravity", self.environment.gravity)?;
        if self.environment.orientation.radians().is_none() {
            return Err(err(
                "environment.orientation",
                format!(
                    "expected \"horizontal\", \"up\", \"down\" or an angle in degrees, found {:?}",
                    self.environment.orientation
                ),
            ));
        }
        nonneg(
            "environment.linear_damping",
            self.environment.linear_damping,
        )?;
        nonneg(
            "environment.angular_damping",
            self.environment.angular_damping,
        )?;
        finite("environment.tip_force[0]", self.environment.tip_force[0])?;
        finite("environment.tip_force[1]", self.environment.tip_force[1])?;
        nonneg("tip.mass", self.tip.mass)?;
        nonneg("tip.radius", self.tip.radius)?;
        nonneg("measurement.noise_std", self.measurement.noise_std)?;
        Ok(())
    }
}

/// Collapse a multi-line parser message into one line.
/// A serde message in words: Rust type names and serde's untagged-enum wording become what
/// the value should be.
fn plain_serde(msg: &str) -> String {
    if msg.contains("untagged enum") {
        return "the value has the wrong type".to_string();
    }
    let mut m = msg.to_string();
    for (from, to) in [
        ("expected usize", "expected a whole number ≥ 0"),
        ("expected u64", "expected a whole number ≥ 0"),
        ("expected u32", "expected a whole number ≥ 0"),
        ("expected f64", "expected a number"),
        ("expected a boolean", "expected true or false"),
    ] {
        m = m.replace(from, to);
    }
    m
}

fn one_line(s: &str) -> String {
    s.split('\n')
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.chars().all(|c| c == '|' || c == '^' || c == ' '))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn built_in_somo_finger_parses_and_matches_the_reference_geometry() {
        let f = FingerDef::default_finger();
        assert_eq!(f.links.count, 10);
        assert_eq!(f.links.length, 0.2);
        assert_eq!(f.links.thickness, 0.34);
        assert_eq!(f.links.mass, 0.00294);
        assert_eq!(f.joints.stiffness, PerJoint::All(168.8));
        assert_eq!(f.joints.friction, PerJoint::All(0.4));
        assert_eq!(f.environment.gravity, 196.2);
        assert_eq!(f.neutral_axis_offset(), 0.17);
    }

    #[test]
    fn negative_mass_is_rejected_naming_the_field() {
        let text = SOMO_FINGER_TOML.replace("mass = 0.00294", "mass = -1");
        let e = FingerDef::from_toml_str(&text, "x.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "x.toml: `links.mass`: expected a positive number, found -1"
        );
    }

    #[test]
    fn stiffness_list_of_wrong_length_is_rejected() {
        let mut f = FingerDef::default_finger();
        let e = f.set("joints.stiffness", "[1.0, 2.0]").unwrap_err();
        assert!(e.to_string().contains("joints.stiffness"), "{e}");
        assert_eq!(
            f,
            FingerDef::default_finger(),
            "a failed override changes nothing"
        );
    }

    #[test]
    fn unknown_field_is_a_parse_error_with_its_name() {
        let text = SOMO_FINGER_TOML.replace("[joints]", "[joints]\nstifness = 3");
        let e = FingerDef::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("stifness"), "{e}");
        assert!(e.to_string().contains("line"), "{e}");
    }

    #[test]
    fn set_overrides_numbers_strings_and_rejects_unknown_keys() {
        let mut f = FingerDef::default_finger();
        f.set("joints.stiffness", "200").unwrap();
        assert_eq!(f.joints.stiffness, PerJoint::All(200.0));
        f.set("environment.orientation", "up").unwrap();
        assert_eq!(
            f.environment.orientation.radians(),
            Some(std::f64::consts::FRAC_PI_2)
        );
        f.set("links.count", "5").unwrap();
        assert_eq!(f.links.count, 5);
        assert!(f.set("links.count", "0").is_err());
        assert!(f.set("links.colour", "3").is_err());
        assert!(f.set("environment.orientation", "sideways").is_err());
    }

    #[test]
    fn untagged_values_are_refused_in_words() {
        let mut f = FingerDef::default_finger();
        let e = f.set("joints.friction", "abc").unwrap_err().to_string();
        assert_eq!(
            e,
            "--set joints.friction: expected one number for every joint or a list of 10 numbers (links.count), found `abc`"
        );
        let e = f
            .set("joints.stiffness", "[1, \"x\"]")
            .unwrap_err()
            .to_string();
        assert!(!e.contains("untagged"), "{e}");
        let e = f
            .set("environment.orientation", "[1, 2]")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("an angle in degrees") && !e.contains("untagged"),
            "{e}"
        );
        let e = f.set("links.count", "\"many\"").unwrap_err().to_string();
        assert!(!e.contains("usize"), "{e}");
        f.set(
            "joints.friction",
            "[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1]",
        )
        .unwrap();
        assert_eq!(f.joints.friction.at(9), Some(1.0));
    }

    #[test]
    fn zero_segments_and_nan_are_rejected() {
        let text = SOMO_FINGER_TOML.replace("count = 10", "count = 0");
        assert!(FingerDef::from_toml_str(&text, "x").is_err());
        let text = SOMO_FINGER_TOML.replace("gravity = 196.2", "gravity = nan");
        let e = FingerDef::from_toml_str(&text, "x").unwrap_err();
        assert!(e.to_string().contains("environment.gravity"), "{e}");
    }
}
