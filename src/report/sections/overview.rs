//! The opening of the report: what it is, the verdict ([`super::verdict`]: the chosen
//! controller and what it does on the finger), the session's identity (name, versions,
//! times) and the user's notes.

use crate::report::document::{Block, h3, p, table};
use crate::session::Session;

/// The introduction, the verdict, the session table and the notes.
pub(crate) fn section(s: &Session, b: &mut Vec<Block>) {
    p(
        b,
        "From a soft robotic finger to a tuned discrete PID: the experiment, the identified model, the controller and its loop, as stored in the session file. Units: t in s, u in actuation units, y = ΔR (tip bending) in cm, ω in rad/s.",
    );
    super::verdict::section(s, b);
    table(
        b,
        "Session",
        &["field", "value"],
        vec![
            vec!["name".into(), s.name.clone()],
            vec!["softpid version".into(), s.softpid_version.clone()],
            vec!["schema version".into(), s.schema_version.to_string()],
            vec![
                "created".into(),
                s.timestamps.created.clone().unwrap_or_else(|| "—".into()),
            ],
            vec![
                "modified".into(),
                s.timestamps.modified.clone().unwrap_or_else(|| "—".into()),
            ],
        ],
        None,
    );
    if !s.notes.trim().is_empty() {
        h3(b, "Notes");
        p(b, s.notes.clone());
    }
}
