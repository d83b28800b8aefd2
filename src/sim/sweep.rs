//! Robustness sweep: one controller over variations of the finger, in parallel (rayon), in a
//! fixed order, with progress reported.
//!
//! A [`Variation`] is a list of `FingerDef::set` overrides (`joints.stiffness = 118.16`,
//! `tip.mass = 0.005` kg, `joints.friction = 0.2`, `measurement.noise_std = 0.002` cm, …)
//! applied to the nominal definition. Each variation starts at rest at the same operating input;
//! the scenario is moved by the difference between its rest ΔR and the nominal one, so every
//! variation tracks the same ramp shape from its own rest bending. Rows come back in the order
//! of the variations whatever the thread schedule (`par_iter().map().collect()` keeps it).
//! `progress(done, total)` is called once per finished variation (from worker threads, in
//! completion order; `done` counts up to `total`).

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::SimError;
use super::evaluate::FingerSetup;
use super::metrics::RunMetrics;
use super::reference::Scenario;
use crate::control::Pid;

/// One finger variation: a name and its overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variation {
    /// Shown in the table, e.g. `stiffness ×0.7`.
    pub name: String,
    /// `(key, TOML value)` pairs for `FingerDef::set`.
    pub overrides: Vec<(String, String)>,
}

/// One row of the sweep table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// The variation.
    pub variation: Variation,
    /// Its metrics, or why it could not run (an invalid override).
    pub result: Result<RunMetrics, String>,
}

impl Variation {
    /// A variation from `(key, value)` pairs.
    pub fn new(name: impl Into<String>, overrides: &[(&str, String)]) -> Self {
        Self {
            name: name.into(),
            overrides: overrides
                .iter()
                .map(|(k, v)| ((*k).to_string(), v.clone()))
                .collect(),
        }
    }
}

/// A per-joint value list scaled by `s` as a TOML array.
pub(super) fn scaled_list(v: &[f64], s: f64) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{}", x * s)).collect();
    format!("[{}]", parts.join(", "))
}

/// The sweep over `setup`'s finger, one factor at a time: stiffness ×0.7, ×0.85, ×1,
/// ×1.15, ×1.3; tip mass 0, 5, 10, 15 g (real, in kg as the definition holds it); friction
/// bound ×0.5, ×1, ×2; measurement noise 0.001, 0.002, 0.005 cm (seed 1).
pub fn default_variations(setup: &FingerSetup) -> Vec<Variation> {
    let n = setup.def.links.count;
    let k = setup.def.joints.stiffness.expand(n);
    let fr = setup.def.joints.friction.expand(n);
    let mut v = Vec::new();
    for s in [0.7, 0.85, 1.0, 1.15, 1.3] {
        v.push(Variation::new(
            format!("stiffness ×{s}"),
            &[("joints.stiffness", scaled_list(&k, s))],
        ));
    }
    for g in [5.0, 10.0, 15.0] {
        v.push(Variation::new(
            format!("tip mass {g} g"),
            &[("tip.mass", format!("{}", g / 1000.0))],
        ));
    }
    for s in [0.5, 2.0] {
        v.push(Variation::new(
            format!("friction ×{s}"),
            &[("joints.friction", scaled_list(&fr, s))],
        ));
    }
    for sd in [0.001, 0.002, 0.005] {
        v.push(Variation::new(
            format!("noise {sd} cm"),
            &[
                ("measurement.noise_std", format!("{sd}")),
                ("measurement.noise_seed", "1".to_string()),
            ],
        ));
    }
    v
}

/// A 5×5 grid: stiffness ×{0.7, 0.85, 1, 1.15, 1.3} × tip mass {0, 3.75, 7.5, 11.25, 15} g.
pub fn grid_5x5(setup: &FingerSetup) -> Vec<Variation> {
    let n = setup.def.links.count;
    let k = setup.def.joints.stiffness.expand(n);
    let mut v = Vec::new();
    for s in [0.7, 0.85, 1.0, 1.15, 1.3] {
        for g in [0.0, 3.75, 7.5, 11.25, 15.0] {
            v.push(Variation::new(
                format!("stiffness ×{s}, tip {g} g"),
                &[
                    ("joints.stiffness", scaled_list(&k, s)),
                    ("tip.mass", format!("{}", g / 1000.0)),
                ],
            ));
        }
    }
    v
}

/// Run `pid` on every variation of `setup` with `scenario` (built for the nominal finger's
/// rest ΔR), in parallel; rows in the order of `variations`. Once `cancelled` says so every
/// run stops at its next sample and the sweep returns [`SimError::Cancelled`].
pub fn sweep(
    setup: &FingerSetup,
    pid: &Pid,
    scenario: &Scenario,
    variations: &[Variation],
    progress: &(dyn Fn(usize, usize) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<SweepRow>, SimError> {
    let nominal = setup.rest_delta_r()?;
    let total = variations.len();
    let done = AtomicUsize::new(0);
    let rows = variations
        .par_iter()
        .map(|var| {
            let result = (|| -> Result<RunMetrics, SimError> {
                let s = setup.with_overrides(&var.overrides)?;
                let shift = s.rest_delta_r()? - nominal;
                Ok(s.simulate_until(pid, &scenario.shifted(shift), cancelled)?
                    .metrics)
            })()
            .map_err(|e| e.to_string());
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(d, total);
            SweepRow {
                variation: var.clone(),
                result,
            }
        })
        .collect();
    if cancelled() {
        return Err(SimError::Cancelled);
    }
    Ok(rows)
}
