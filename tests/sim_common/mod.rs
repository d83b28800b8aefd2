//! Helpers of the closed-loop tests: the thesis reference models (copies in
//! `tests/data/reference/closedloop/`, located and loaded by `tests/common`) and the candidate
//! set built from them.
#![allow(dead_code, clippy::unwrap_used)]

use softpid::ident::Model;
use softpid::sim::candidates::{CandidateModels, NamedModel};

#[path = "../common/mod.rs"]
mod common;

/// A reference model from `tests/data/reference/closedloop/NAME.json` ([`common::closedloop_model`]).
pub fn model(name: &str) -> Model {
    common::closedloop_model(name)
}

/// ARMAX(2) recommended, ARMAX(3) its neighbour, ARX(2,2) for the baseline.
pub fn thesis_models() -> CandidateModels {
    CandidateModels {
        recommended: NamedModel {
            name: "ARMAX(2)".into(),
            model: model("armax2"),
        },
        neighbours: vec![NamedModel {
            name: "ARMAX(3)".into(),
            model: model("armax3"),
        }],
        baseline: Some(NamedModel {
            name: "ARX(2,2)".into(),
            model: model("arx2"),
        }),
    }
}

/// Relative difference |a − b|/|b|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
