//! Tuning rules from (ku, Pu) and the Ziegler–Nichols gains of the reference models.
#![allow(clippy::unwrap_used)]

mod control_common;

use control_common::{anchor_plant, load_model, rel};
use softpid::control::ultimate::ultimate_p_only;
use softpid::control::{Tf, TuningRule};

#[test]
fn rules_follow_their_documented_formulas() {
    let (ku, pu) = (120.0, 0.16);
    let g = TuningRule::ZnPid.gains(ku, pu).unwrap();
    assert!(rel(g.kp, 0.6 * ku) < 1e-15);
    assert!(rel(g.ki, 2.0 * g.kp / pu) < 1e-15);
    assert!(rel(g.kd, g.kp * pu / 8.0) < 1e-15);
    let p = TuningRule::ZnP.gains(ku, pu).unwrap();
    assert_eq!((p.kp, p.ki, p.kd), (0.5 * ku, 0.0, 0.0));
    let pi = TuningRule::ZnPi.gains(ku, pu).unwrap();
    assert!(rel(pi.kp, 0.45 * ku) < 1e-15 && rel(pi.ki, 0.54 * ku / pu) < 1e-12 && pi.kd == 0.0);
    let tl = TuningRule::TyreusLuyben.gains(ku, pu).unwrap();
    assert!(rel(tl.kp, ku / 2.2) < 1e-15 && rel(tl.ki, tl.kp / (2.2 * pu)) < 1e-15);
    assert!(rel(tl.kd, tl.kp * pu / 6.3) < 1e-15);
    let ps = TuningRule::Pessen.gains(ku, pu).unwrap();
    assert!(
        rel(ps.kp, 0.7 * ku) < 1e-15
            && rel(ps.ki, ps.kp / (0.4 * pu)) < 1e-15
            && rel(ps.kd, 0.15 * ps.kp * pu) < 1e-15
    );
    let so = TuningRule::SomeOvershoot.gains(ku, pu).unwrap();
    assert!(
        rel(so.kp, ku / 3.0) < 1e-15
            && rel(so.ki, so.kp / (0.5 * pu)) < 1e-15
            && rel(so.kd, so.kp * pu / 3.0) < 1e-15
    );
    let no = TuningRule::NoOvershoot.gains(ku, pu).unwrap();
    assert!(rel(no.kp, 0.2 * ku) < 1e-15 && rel(no.kd, no.kp * pu / 3.0) < 1e-15);
    for r in TuningRule::ALL {
        assert_eq!(TuningRule::from_name(r.name()), Some(r));
        assert!(
            r.gains(f64::NAN, pu).is_err()
                && r.gains(ku, 0.0).is_err()
                && r.gains(-1.0, pu).is_err()
        );
    }
}

#[test]
fn ziegler_nichols_on_the_anchor_plant_reproduces_the_anchor_gains() {
    // control_anchor.py uses KP, KI, KD = 148.95, 1325.45, 4.19: ZN from its Ku, Pu, rounded.
    let u = ultimate_p_only(&anchor_plant(), true).unwrap().unwrap();
    let g = TuningRule::ZnPid.gains(u.ku, u.pu.unwrap()).unwrap();
    assert!((g.kp - 148.95).abs() < 0.02, "{}", g.kp);
    assert!((g.ki - 1325.45).abs() / 1325.45 < 1e-3, "{}", g.ki);
    assert!((g.kd - 4.19).abs() < 0.005, "{}", g.kd);
}

#[test]
fn ziegler_nichols_gains_for_the_armax2_finger_model() {
    // ku, Pu of kp·Ts/(z−1)·G (the anchor method gives 110.96104263100486, 0.16309053392700767).
    let g = Tf::from_model(&load_model("armax2")).unwrap();
    let u = ultimate_p_only(&g, true).unwrap().unwrap();
    let zn = TuningRule::ZnPid.gains(u.ku, u.pu.unwrap()).unwrap();
    let (ku, pu) = (110.96104263100486, 0.16309053392700767);
    assert!(rel(zn.kp, 0.6 * ku) < 1e-9, "{}", zn.kp);
    assert!(rel(zn.ki, 1.2 * ku / pu) < 1e-9, "{}", zn.ki);
    assert!(rel(zn.kd, 0.075 * ku * pu) < 1e-9, "{}", zn.kd);
    // 66.5766, 816.438, 1.35725 to six figures.
    assert!(
        (zn.kp - 66.5766).abs() < 1e-4
            && (zn.ki - 816.438).abs() < 1e-3
            && (zn.kd - 1.35725).abs() < 1e-5
    );
}
