//! Shared helpers of the session and report tests: a complete session built from the
//! default thesis scenario.
#![allow(clippy::unwrap_used, dead_code)]

use softpid::session::{Session, pipeline};

#[path = "../common/mod.rs"]
pub mod common;

/// The reference ARMAX(3) model of the thesis workflow (tests/data/reference/closedloop).
pub fn reference_model() -> softpid::ident::Model {
    common::closedloop_model("armax3")
}

/// The default scenario with every step run (experiment, identification, tuning).
pub fn full_session() -> Session {
    pipeline::example_session().unwrap()
}
