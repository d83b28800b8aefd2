//! "Finger": the finger definition the session carries (links, stiffness, actuation gain,
//! gravity, world scale) and its integration settings, in simulation units.

use crate::report::document::{Block, h, p, table};
use crate::report::text::fmt_num;
use crate::session::Session;

/// The finger section.
pub(crate) fn section(s: &Session, b: &mut Vec<Block>) {
    h(b, "Finger");
    let f = &s.finger.definition;
    p(
        b,
        format!(
            "{} — {} (definition {}, copied into the session).",
            f.name,
            if f.description.is_empty() {
                "no description"
            } else {
                &f.description
            },
            s.finger.source.as_deref().unwrap_or("built in")
        ),
    );
    let k = f.joints.stiffness.expand(f.links.count);
    let kmin = k.iter().copied().fold(f64::INFINITY, f64::min);
    let kmax = k.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    table(
        b,
        "Finger parameters (simulation units, world scale as given)",
        &["parameter", "value"],
        vec![
            vec!["links".into(), f.links.count.to_string()],
            vec!["link length".into(), fmt_num(f.links.length)],
            vec!["link mass (kg)".into(), fmt_num(f.links.mass)],
            vec![
                "joint stiffness".into(),
                if kmin == kmax {
                    fmt_num(kmin)
                } else {
                    format!("{} … {}", fmt_num(kmin), fmt_num(kmax))
                },
            ],
            vec!["actuation gain".into(), fmt_num(f.actuation.gain)],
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
