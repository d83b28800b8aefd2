//! The CLI's plausibility warnings before long work ([`crate::sim::plausibility`]): printed
//! to stderr as `warning: …` before the work starts, never blocking it (Ctrl-C stops a run
//! that turns out too long).

use std::path::Path;

use super::simulate::Args as SimulateArgs;
use crate::experiment::{Dataset, PrbsDesign};
use crate::plant::{FingerDef, SimSettings};
use crate::session::Session;
use crate::sim::plausibility::{self, Plausibility, Work};
use crate::sim::sweep::default_variations;
use crate::sim::{FingerSetup, Reference, Scenario};

/// Print each warning as `warning: …` on stderr.
pub fn print(p: &Plausibility) {
    for w in &p.warnings {
        eprintln!("warning: {w}");
    }
}

/// `softpid experiment`: the design on the finger.
pub fn experiment(def: &FingerDef, settings: &SimSettings, design: &PrbsDesign) {
    let work = [Work::experiment("the experiment", design, 1)];
    print(&plausibility::check(def, settings, &work));
}

/// `softpid experiment --input-from`: the recorded input replayed on the finger.
pub fn replay(def: &FingerDef, settings: &SimSettings, recorded: &Dataset) {
    let work = [Work {
        what: "the replay".into(),
        ts: recorded.ts,
        samples: recorded.len(),
        runs: 1,
        fresh: true,
    }];
    print(&plausibility::check(def, settings, &work));
}

/// The scenario `softpid simulate` will run: its reference (the run itself reports a bad
/// one; here it only counts as nothing) and the checks.
fn scenario(args: &SimulateArgs) -> Option<Scenario> {
    let main = match args.reference.as_str() {
        "ramp" => Reference::thesis_ramp(0.0),
        "step" => Reference::default_step(0.0, 0.25),
        "sine" => Reference::default_sine(0.0),
        f => Reference::load_csv(Path::new(f)).ok()?,
    };
    Some(if args.no_checks {
        Scenario::plain(main)
    } else {
        Scenario::with_checks(main)
    })
}

/// `softpid simulate` without `--session`: the controller's run on the finger (unless
/// `--plant model`), the baseline's (and its experiment without `--baseline-model`), the
/// robustness sweep.
pub fn simulate(args: &SimulateArgs, setup: &FingerSetup, ts: f64) {
    let Some(sc) = scenario(args) else {
        return;
    };
    let mut work = Vec::new();
    if args.baseline && args.baseline_model.is_none() {
        work.push(Work::experiment(
            "the baseline's experiment",
            &PrbsDesign::default(),
            1,
        ));
    }
    if args.plant != "model" {
        let (what, runs) = if args.baseline {
            ("the simulation with its baseline", 2)
        } else {
            ("the simulation", 1)
        };
        work.push(Work::closed_loop(what, &sc, ts, runs));
    }
    if args.sweep {
        let n = default_variations(setup).len();
        work.push(Work::closed_loop("the robustness sweep", &sc, ts, n));
    }
    print(&plausibility::check(&setup.def, &setup.settings, &work));
}

/// A session's steps (`softpid run`, `softpid simulate --session`).
pub fn session(s: &Session, work: &[Work]) {
    print(&crate::session::plausibility::check(s, work));
}
