//! "Finger": the finger as used — the definition the session carries, where it came from
//! (a preset of `assets/fingers/`, a TOML file, the built-in finger) and, when a field was
//! edited (in the Finger step or with `--set`), "modified from somo-finger.toml" with every
//! parameter that differs from that file, by its TOML key (`joints.friction`, `tip.mass`,
//! `measurement.noise_std`, …); then the main parameters and the integration settings.
//!
//! Units are the finger file's simulation units (world scale X: lengths × X, stiffnesses and
//! torques × X², masses in kg, damping per the file, noise in cm of ΔR).
//!
//! The origin is compared with the presets shipped in `assets/fingers/` (built into the
//! binary, so the report does not depend on the folder it is run from) when the source names
//! one of them, else with the file at the source path when it can be read; otherwise the
//! report says the differences cannot be listed.

use std::path::Path;

use serde_json::Value;

use crate::plant::FingerDef;
use crate::report::document::{Block, h, p, table};
use crate::report::text::fmt_num;
use crate::session::Session;

/// The finger presets shipped in `assets/fingers/`, by file name.
const PRESETS: [(&str, &str); 3] = [
    (
        "somo-finger.toml",
        include_str!("../../../assets/fingers/somo-finger.toml"),
    ),
    (
        "stiff-short.toml",
        include_str!("../../../assets/fingers/stiff-short.toml"),
    ),
    (
        "tip-mass.toml",
        include_str!("../../../assets/fingers/tip-mass.toml"),
    ),
];

/// Where the session's finger came from: a name to show ("somo-finger.toml") and the
/// definition as it was there, `None` when it cannot be read.
fn origin(source: Option<&str>) -> (String, Option<FingerDef>) {
    let Some(src) = source else {
        return (
            "the built-in somo-finger".into(),
            Some(FingerDef::default_finger()),
        );
    };
    let path = Path::new(src);
    let file = path
        .file_name()
        .map_or(src.to_string(), |f| f.to_string_lossy().into_owned());
    let preset = PRESETS.iter().find(|(name, _)| {
        *name == file
            && path
                .parent()
                .is_some_and(|d| d.ends_with("assets/fingers") || d.as_os_str().is_empty())
    });
    let def = match preset {
        Some((name, text)) => FingerDef::from_toml_str(text, name).ok(),
        None => FingerDef::load(path).ok(),
    };
    (file, def)
}

/// Leaves of a JSON value by dotted key (arrays are leaves).
fn leaves(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(&key, x, out);
            }
        }
        _ => out.push((prefix.to_string(), v.clone())),
    }
}

/// A TOML value as the report shows it.
fn show(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => "— (not set)".into(),
        Some(Value::Number(n)) => n.as_f64().map_or(n.to_string(), fmt_num),
        Some(Value::String(s)) => format!("\"{s}\""),
        Some(Value::Array(a)) => format!(
            "[{}]",
            a.iter()
                .map(|x| show(Some(x)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Some(x) => x.to_string(),
    }
}

/// Every parameter whose value differs between `from` and `used`: (TOML key, value in
/// `from`, value used), in the order of the finger file.
pub(crate) fn differences(from: &FingerDef, used: &FingerDef) -> Vec<(String, String, String)> {
    let (Ok(a), Ok(b)) = (serde_json::to_value(from), serde_json::to_value(used)) else {
        return Vec::new();
    };
    let (mut la, mut lb) = (Vec::new(), Vec::new());
    leaves("", &a, &mut la);
    leaves("", &b, &mut lb);
    let mut keys: Vec<&String> = lb.iter().map(|(k, _)| k).collect();
    for (k, _) in &la {
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let get =
        |l: &[(String, Value)], k: &str| l.iter().find(|(x, _)| x == k).map(|(_, v)| v.clone());
    keys.into_iter()
        .filter_map(|k| {
            let (va, vb) = (get(&la, k), get(&lb, k));
            let same = match (&va, &vb) {
                (Some(Value::Number(x)), Some(Value::Number(y))) => x.as_f64() == y.as_f64(),
                _ => va == vb,
            };
            (!same).then(|| (k.clone(), show(va.as_ref()), show(vb.as_ref())))
        })
        .collect()
}

/// The finger section.
pub(crate) fn section(s: &Session, b: &mut Vec<Block>) {
    h(b, "Finger");
    let f = &s.finger.definition;
    let (from, def) = origin(s.finger.source.as_deref());
    let at = s
        .finger
        .source
        .as_deref()
        .map_or(String::new(), |p| format!(" ({p})"));
    let desc = if f.description.is_empty() {
        "no description"
    } else {
        &f.description
    };
    let diffs = def.as_ref().map(|d| differences(d, f));
    let provenance = match &diffs {
        Some(d) if d.is_empty() => format!("the definition of {from}{at}, unmodified"),
        Some(d) => format!(
            "modified from {from}{at}: {} parameter{} differ{}, listed below",
            d.len(),
            if d.len() == 1 { "" } else { "s" },
            if d.len() == 1 { "s" } else { "" }
        ),
        None => format!(
            "from {from}{at}, which cannot be read here, so the differences from it cannot be listed"
        ),
    };
    p(
        b,
        format!(
            "{} — {desc}. As used: {provenance}; the definition is copied into the session.",
            f.name
        ),
    );
    // The one input range every step honours (docs/architecture.md §3.12), its source and
    // what it reaches at the operating point.
    let setup = crate::session::pipeline::finger_setup(s);
    let reach = match setup.band() {
        Ok(Some(band)) => format!(
            " At the operating input u₀ = {}: {} (a 5 % margin kept free for the feedback at either end).",
            crate::sim::reach::short(setup.u0),
            band.describe()
        ),
        _ => String::new(),
    };
    p(b, format!("Actuator: {}.{reach}", s.finger.range_words()));
    if let Some(c) = &s.finger.calibration {
        p(
            b,
            format!(
                "The {} — every run on the finger in this report is on it.",
                c.summary()
            ),
        );
        table(
            b,
            "Calibrated parameters (simulation-error fit, docs/architecture.md §3.13)",
            &["parameter", "nominal", "fitted", "± std", "unit"],
            c.result
                .params
                .iter()
                .map(|f| {
                    vec![
                        f.param.name().to_string(),
                        fmt_num(f.nominal),
                        fmt_num(f.value),
                        f.std.map_or("—".to_string(), fmt_num),
                        f.param.unit().to_string(),
                    ]
                })
                .collect(),
            None,
        );
        for w in c.result.warnings() {
            p(b, format!("Calibration warning: {w}."));
        }
    }
    if let Some(d) = diffs.filter(|d| !d.is_empty()) {
        table(
            b,
            &format!("Parameters that differ from {from} (TOML keys, simulation units)"),
            &["parameter", &format!("in {from}"), "as used"],
            d.into_iter().map(|(k, a, u)| vec![k, a, u]).collect(),
            None,
        );
    }
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo == hi {
            fmt_num(lo)
        } else {
            format!("{} … {}", fmt_num(lo), fmt_num(hi))
        }
    };
    let n = f.links.count;
    table(
        b,
        "Finger parameters as used (simulation units, world scale as given)",
        &["parameter", "value"],
        vec![
            vec!["links".into(), n.to_string()],
            vec!["link length".into(), fmt_num(f.links.length)],
            vec!["link mass (kg)".into(), fmt_num(f.links.mass)],
            vec![
                "joint stiffness".into(),
                range(&f.joints.stiffness.expand(n)),
            ],
            vec![
                "joint friction (Coulomb bound)".into(),
                range(&f.joints.friction.expand(n)),
            ],
            vec![
                "joint viscous damping".into(),
                range(&f.joints.viscous_damping.expand(n)),
            ],
            vec!["actuation gain".into(), fmt_num(f.actuation.gain)],
            vec!["actuation lag (s)".into(), fmt_num(f.actuation.lag)],
            vec!["tip mass (kg)".into(), fmt_num(f.tip.mass)],
            vec![
                "measurement noise (cm)".into(),
                fmt_num(f.measurement.noise_std),
            ],
            vec!["gravity".into(), fmt_num(f.environment.gravity)],
            vec!["world scale".into(), fmt_num(f.world_scale)],
            vec![
                "integrator / max sub-step (s)".into(),
                format!(
                    "{:?} / {}",
                    s.finger.sim.integrator,
                    fmt_num(s.finger.sim.max_step)
                ),
            ],
        ],
        None,
    );
}
