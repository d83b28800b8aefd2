//! The actuator's reach (docs/architecture.md §3.12): the reachable ΔR band against the static
//! map (a synthetic saturating map and the SoMo finger's), steps laid inside it and a step
//! beyond it reported as such rather than as the controller's failure, and the operating point
//! that centres a ramp too large for a stiff finger.
#![allow(clippy::unwrap_used, missing_docs)]

use softpid::control::Pid;
use softpid::plant::FingerDef;
use softpid::plant::chain::Chain;
use softpid::sim::qualify::{StepPlan, run_plant};
use softpid::sim::reach::{Laid, RANGE_MARGIN, band, centring_u0, input_for, lay_step};
use softpid::sim::{FingerSetup, SimError};

/// A map that saturates: r = 2·tanh(u/20) cm, which no input takes above 2 cm.
fn saturating(u: f64) -> Result<f64, SimError> {
    Ok(2.0 * (u / 20.0).tanh())
}

#[test]
fn a_saturating_map_bounds_the_band_and_no_input_reaches_beyond_its_asymptote() {
    let b = band((0.0, 40.0), RANGE_MARGIN, &saturating).unwrap();
    assert_eq!(b.inputs(), (2.0, 38.0));
    assert!(
        (b.r_lo - 2.0 * (0.1_f64).tanh()).abs() < 1e-12,
        "{}",
        b.r_lo
    );
    assert!(
        (b.r_hi - 2.0 * (1.9_f64).tanh()).abs() < 1e-12,
        "{}",
        b.r_hi
    );
    // Inside: the inverse, 20·atanh(r/2), to the bisection's 1e-4 of the range.
    let u = input_for(&saturating, 1.0, (0.0, 40.0)).unwrap().unwrap();
    assert!((u - 20.0 * (0.5_f64).atanh()).abs() < 5e-3, "{u}");
    // Beyond the asymptote no input gives it, however far the bracket widens.
    assert_eq!(input_for(&saturating, 2.5, (0.0, 40.0)).unwrap(), None);
    // A step from near the top cannot go up; it is laid down, and says that no input gives it.
    let top = b.r_hi - 0.01;
    let l = lay_step(&b, &saturating, top, 0.25).unwrap();
    assert_eq!(l.height(), Some(-0.25));
    let note = l.note("from the top", &b).unwrap();
    assert!(note.contains("needs more than any input gives"), "{note}");
}

#[test]
fn the_somo_fingers_band_is_its_static_map_at_the_margins_and_the_top_step_is_laid_down() {
    let setup = FingerSetup::new(FingerDef::default_finger());
    let chain = Chain::new(&setup.def).unwrap();
    let m = |u: f64| chain.delta_r(&chain.equilibrium(u).unwrap());
    let b = setup.band().unwrap().unwrap();
    assert_eq!(b.range, (0.0, 40.0));
    // The SoMo map rises with u over the range, so the band is its value at 2 and at 38.
    assert!((b.r_lo - m(2.0)).abs() < 1e-12 && (b.r_hi - m(38.0)).abs() < 1e-12);
    // The thesis ramp from u₀ = 27.5 (0.5 cm up) fits: it needs u = 37.6 at its top.
    let sc = setup.thesis_scenario().unwrap();
    assert!(setup.check_reach(&sc, "the thesis ramp").unwrap().is_ok());
    let r0 = setup.rest_delta_r().unwrap();
    let top_input = input_for(&setup.static_map().unwrap(), r0 + 0.5, b.range)
        .unwrap()
        .unwrap();
    assert!((top_input - 37.6).abs() < 0.1, "{top_input}");
    // The +0.25 cm step from the top needs u ≈ 42.7: laid down; the others are kept.
    let plan = StepPlan::of(&setup).unwrap();
    assert_eq!(plan.thesis, Laid::Kept { height: 0.25 });
    assert_eq!(plan.down, Laid::Kept { height: -0.25 });
    let Laid::Flipped {
        wanted,
        height,
        needs_u: Some(u),
    } = plan.top
    else {
        panic!("{:?}", plan.top)
    };
    assert_eq!((wanted, height), (0.25, -0.25));
    assert!((m(u) - (r0 + 0.75)).abs() < 1e-3, "m({u}) = {}", m(u));
    assert!((u - 42.7).abs() < 0.1, "{u}");
    assert_eq!(plan.notes.len(), 1, "{:?}", plan.notes);
}

#[test]
fn a_step_beyond_the_range_is_reported_as_such_and_not_as_the_controllers_failure() {
    let (s, _) = softpid::session::store::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/example.json"),
    )
    .unwrap();
    let setup = softpid::session::pipeline::finger_setup(&s);
    let pid = Pid::new(s.controller.result.unwrap().pid).unwrap();
    let mut r = run_plant(&setup, &pid).unwrap();
    assert!(r.passes(), "{:?}", r.failures());
    // The same result had the step from the top been beyond the range either way: not run,
    // and nothing counted against the controller.
    let mut plan = r.plan.clone().unwrap();
    plan.top = Laid::Beyond {
        wanted: 0.25,
        needs_u: Some(42.7),
    };
    r.plan = Some(plan.clone());
    r.step_top = None;
    assert!(r.passes(), "{:?}", r.failures());
    let note = plan
        .top
        .note("from the ramp's top", &setup.band().unwrap().unwrap());
    let note = note.unwrap();
    assert!(
        note.contains("beyond the actuator range: needs u ≈ 42.7, range 0–40")
            && note.contains("not counted against the controller"),
        "{note}"
    );
    // Whereas a step that was laid and did not run is a failure.
    plan.top = Laid::Kept { height: 0.25 };
    r.plan = Some(plan);
    assert!(!r.passes());
}

#[test]
fn a_finger_too_stiff_for_the_ramp_is_refused_with_the_input_and_the_centring_operating_point() {
    let mut def = FingerDef::default_finger();
    def.set("joints.stiffness", "260").unwrap();
    let setup = FingerSetup::new(def);
    let sc = setup.thesis_scenario().unwrap();
    let u = setup
        .check_reach(&sc, "the thesis ramp from u₀ = 27.5")
        .unwrap()
        .unwrap_err();
    let needs = u.needs_u.unwrap();
    assert!(needs > 40.0 && (needs - 43.1).abs() < 0.2, "{needs}");
    let u0 = u.centre_u0.unwrap();
    let text = u.to_string();
    assert!(
        text.contains("needs u ≈ 43.1, range 0–40")
            && text.contains(&format!("centres it (--u0 {u0:.1})")),
        "{text}"
    );
    // At that u₀ the ramp's inputs lie symmetric about the middle of the range (20) and fit.
    let map = setup.static_map().unwrap();
    let r0 = map(u0).unwrap();
    let top = input_for(&map, r0 + 0.5, (0.0, 40.0)).unwrap().unwrap();
    assert!(((u0 + top) / 2.0 - 20.0).abs() < 0.1, "{u0} … {top}");
    let b = setup.band().unwrap().unwrap();
    assert_eq!(
        centring_u0(&b, &map, (0.0, 0.5)).unwrap(),
        Some(u0),
        "one centring rule"
    );
    let moved = FingerSetup {
        u0,
        ..setup.clone()
    };
    let sc = moved.thesis_scenario().unwrap();
    assert!(moved.check_reach(&sc, "the ramp").unwrap().is_ok());
}
