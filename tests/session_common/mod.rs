//! Shared helpers of the session and report tests: a complete session built from the
//! default thesis scenario.
#![allow(clippy::unwrap_used, dead_code)]

use softpid::session::{Session, pipeline};

/// The reference ARMAX(3) model of the thesis workflow (tests/data/reference/closedloop).
pub fn reference_model() -> softpid::ident::Model {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/reference/closedloop/armax3.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The default scenario with every step run (experiment, identification, tuning).
pub fn full_session() -> Session {
    pipeline::example_session().unwrap()
}
