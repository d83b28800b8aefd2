//! The robust qualification's parts: the plant cases, the contact's size, and the checks
//! failing where they must (a proportional-only loop cannot recover from the contact).
#![allow(clippy::unwrap_used, missing_docs)]

use softpid::control::{Pid, PidConfig};
use softpid::plant::FingerDef;
use softpid::plant::chain::Chain;
use softpid::sim::FingerSetup;
use softpid::sim::qualify::{
    TIP_FORCE_OPEN_LOOP_CM, contact_force, qualification_set, run_plant, select_cases,
    worst_case_rmse,
};

/// The SoMo finger without its input range (the operating points stay at u₀ ∓ 7.5).
fn unlimited_finger() -> FingerDef {
    let mut d = FingerDef::default_finger();
    d.actuation.u_min = None;
    d.actuation.u_max = None;
    d
}

#[test]
fn the_operating_point_cases_stay_where_the_thesis_ramp_fits_the_range() {
    // 0–40 with the 5 % margin: the ramp (0.5 cm) from u₀ > 27.9 needs more than u = 38, so of
    // u₀ ∓ 7.5 only 20 remains.
    let setup = FingerSetup::new(FingerDef::default_finger());
    let ops: Vec<String> = qualification_set(&setup)
        .into_iter()
        .filter(|c| c.u0.is_some())
        .map(|c| c.name)
        .collect();
    assert_eq!(ops, ["u₀ = 20"]);
    // From u₀ = 20 both fit: 12.5 and 27.5.
    let at20 = FingerSetup {
        u0: 20.0,
        ..setup.clone()
    };
    let ops: Vec<Option<f64>> = qualification_set(&at20)
        .into_iter()
        .filter_map(|c| c.u0.map(Some))
        .collect();
    assert_eq!(ops, [Some(12.5), Some(27.5)]);
}

#[test]
fn the_qualification_set_holds_the_nine_plant_cases() {
    let setup = FingerSetup::new(unlimited_finger());
    let names: Vec<String> = qualification_set(&setup)
        .into_iter()
        .map(|c| c.name)
        .collect();
    assert_eq!(
        names,
        [
            "tip mass 10 g",
            "friction ×0.5",
            "friction ×2",
            "stiffness ×0.85",
            "stiffness ×1.15",
            "noise 0.002 cm, seed 1",
            "noise 0.002 cm, seed 2",
            "u₀ = 20",
            "u₀ = 35"
        ]
    );
    let noisy: Vec<bool> = qualification_set(&setup).iter().map(|c| c.noisy).collect();
    assert_eq!(noisy.iter().filter(|n| **n).count(), 2);
}

#[test]
fn plant_cases_are_picked_on_the_command_line_by_their_slugs() {
    let set = qualification_set(&FingerSetup::new(unlimited_finger()));
    let slugs: Vec<String> = set.iter().map(|c| c.slug()).collect();
    assert_eq!(
        slugs,
        [
            "tip-mass-10-g",
            "friction-0.5",
            "friction-2",
            "stiffness-0.85",
            "stiffness-1.15",
            "noise-0.002-cm-seed-1",
            "noise-0.002-cm-seed-2",
            "u0-20",
            "u0-35"
        ]
    );
    let names = |sel: &str| -> Vec<String> {
        select_cases(&set, sel)
            .unwrap()
            .into_iter()
            .map(|c| c.name)
            .collect()
    };
    assert_eq!(names("all").len(), 9);
    // A word picks every case it is part of, in the set's order; the name as shown works too.
    assert_eq!(
        names("u0-35, friction"),
        ["friction ×0.5", "friction ×2", "u₀ = 35"]
    );
    assert_eq!(names("u₀ = 20"), ["u₀ = 20"]);
    assert_eq!(names("seed-2"), ["noise 0.002 cm, seed 2"]);
    let e = select_cases(&set, "friction,gravity").unwrap_err();
    assert!(e.starts_with("no plant case matches `gravity`; the cases are all, tip-mass-10-g"));
    assert!(
        select_cases(&set, " , ")
            .unwrap_err()
            .contains("no plant case given")
    );
}

#[test]
fn the_contact_moves_the_resting_finger_by_0_1_cm_open_loop() {
    let setup = FingerSetup::new(FingerDef::default_finger());
    let f = contact_force(&setup).unwrap();
    let mut chain = Chain::new(&setup.def).unwrap();
    let r0 = chain.delta_r(&chain.equilibrium(setup.u0).unwrap());
    chain.tip_force = [0.0, f];
    let r1 = chain.delta_r(&chain.equilibrium(setup.u0).unwrap());
    let moved = r1 - r0;
    assert!(
        (moved + TIP_FORCE_OPEN_LOOP_CM).abs() < 1e-5,
        "the contact moves the rest bending by {moved} cm"
    );
}

#[test]
fn a_proportional_loop_fails_the_contact_and_the_worst_case_skips_noise() {
    let setup = FingerSetup::new(FingerDef::default_finger());
    // P only: a static error remains after the contact (and on the ramp).
    let pid = Pid::new(PidConfig::new(2.0, 0.0, 0.0, 0.01)).unwrap();
    let r = run_plant(&setup, &pid).unwrap();
    let c = r.contact.unwrap();
    assert!(!c.ok && c.max_error_after.unwrap() > 0.005, "{c:?}");
    assert!(!r.passes());
    assert!(
        r.failures().iter().any(|f| f.contains("contact")),
        "{:?}",
        r.failures()
    );
    assert_eq!(worst_case_rmse(0.001, &[]), 0.001);
}
