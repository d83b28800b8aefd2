//! Exact gain/phase margins and Ms: a closed-form loop, and the python-control anchor
//! loops — agreeing where python-control is right, and documenting where its `margin()`
//! is not (spurious ω = 0 gain margins, an inaccurate 'frd' fallback, a missed crossover).
//! Reference numbers: python-control 0.10.2 + numpy 2.3.5 running
//! the peer script `control_anchor.py` (tests/data/reference/README.md) (and its `exact_margins`) in a venv.
#![allow(clippy::unwrap_used)]

mod control_common;

use control_common::{anchor_plant, rel};
use softpid::control::analysis::LoopAnalysis;
use softpid::control::margins::margins;
use softpid::control::rlocus::LocusProblem;
use softpid::control::{C64, Derivative, Pid, PidConfig, Poly, Tf};

const PI: f64 = std::f64::consts::PI;
const TS: f64 = 0.01;
const GAINS: (f64, f64, f64) = (148.95, 1325.45, 4.19);

fn assert_gain_crossover(l: &Tf, w: f64) {
    let v = l.freq_response(w);
    assert!((v.norm() - 1.0).abs() < 1e-12, "|L| = {} at {w}", v.norm());
}

#[test]
fn integrator_loop_has_sixty_degrees_and_gain_margin_two() {
    // L = 1/(z − 1): |e^{jθ} − 1| = 2 sin(θ/2) = 1 → θ = π/3; ∠L = −(θ/2 + π/2) → PM = 60°.
    // L(−1) = −1/2 → GM = 2 at the Nyquist frequency; S = (z − 1)/z → Ms = 2 at z = −1.
    let l = Tf::new(Poly::constant(1.0), Poly::new(vec![-1.0, 1.0]), TS).unwrap();
    let m = margins(&l).unwrap();
    assert!(rel(m.pm.unwrap(), 60.0) < 1e-9, "{:?}", m.pm);
    assert!(rel(m.wgc.unwrap(), PI / 3.0 / TS) < 1e-9);
    assert!(rel(m.gm.unwrap(), 2.0) < 1e-12);
    assert!(rel(m.wpc.unwrap(), PI / TS) < 1e-12);
    assert!(rel(m.ms.unwrap(), 2.0) < 1e-12);
    // The closed loop is deadbeat: one pole at z = 0, no ζ or ωn.
    let an = LoopAnalysis::new(&l).unwrap();
    assert!(an.stable && an.poles[0].abs < 1e-15 && an.poles[0].zeta.is_none());
    assert_eq!(an.constants.loop_type, 1);
}

#[test]
fn scaled_integrator_loop_margin_follows_the_formula() {
    // L = k/(z − 1): θc = 2 asin(k/2), PM = 90° − θc/2 (degrees), GM = 2/k.
    for k in [0.3, 0.7, 1.5] {
        let l = Tf::new(Poly::constant(k), Poly::new(vec![-1.0, 1.0]), TS).unwrap();
        let m = margins(&l).unwrap();
        let th = 2.0 * (k / 2.0f64).asin();
        assert!(rel(m.pm.unwrap(), 90.0 - th.to_degrees() / 2.0) < 1e-9);
        assert!(rel(m.gm.unwrap(), 2.0 / k) < 1e-12);
    }
}

#[test]
fn thesis_pid_loop_margins_are_exact_where_python_control_falls_back_to_a_grid() {
    // C·Ts/(z−1)·G on the anchor plant. python-control margin(): gm = 1.979069399936143 at
    // 28.68898222361673 rad/s (its 'frd' fallback; 1.7e-3 off), pm = 21.953640628003342° at
    // 3.8624777215809414 rad/s. Exact (anchor exact_margins, numpy roots): gm =
    // 1.9757626635315877 at 28.684946330569115, further phase crossovers at K = 743.951512748883
    // (194.96229112447963 rad/s) and 1023.7139035029094 (z = −1); its pm 21.95363710150778° at
    // 3.862477121321568 is unpolished (|L| ≠ 1 there to 1e-7).
    let (kp, ki, kd) = GAINS;
    let pid = Pid::new(PidConfig::thesis(kp, ki, kd, TS)).unwrap();
    let l = pid.tf().unwrap().series(&anchor_plant()).unwrap();
    let m = margins(&l).unwrap();
    assert!(rel(m.gm.unwrap(), 1.9757626635315877) < 1e-9);
    assert!(
        rel(m.gm.unwrap(), 1.979069399936143) > 1e-3,
        "python-control's grid value"
    );
    assert!(rel(m.wpc.unwrap(), 28.684946330569115) < 1e-9);
    let ks: Vec<f64> = m.phase_crossovers.iter().map(|c| c.k).collect();
    assert_eq!(ks.len(), 3);
    assert!(rel(ks[1], 743.951512748883) < 1e-9 && rel(ks[2], 1023.7139035029094) < 1e-9);
    assert_eq!(m.phase_crossovers[2].theta, PI);
    // Phase margin: python-control's value to 1e-8; |L| = 1 at our crossover to 1e-12.
    assert!(rel(m.pm.unwrap(), 21.953640628003342) < 1e-8);
    assert!(rel(m.wgc.unwrap(), 3.8624777215809414) < 1e-8);
    assert_gain_crossover(&l, m.wgc.unwrap());
    // The gain margin is where the closed loop reaches the circle.
    let p = LocusProblem::of_loop(&l);
    assert!(
        p.is_stable(m.gm.unwrap() * (1.0 - 1e-9)) && !p.is_stable(m.gm.unwrap() * (1.0 + 1e-9))
    );
    // Closed-loop poles: python-control poles(feedback(L, 1)).
    let an = LoopAnalysis::new(&l).unwrap();
    let expect = [
        C64::new(0.9538093878453797, 0.2777204419120965),
        C64::new(0.9922928201546222, 0.036230755603358686),
    ];
    for e in expect {
        for z in [e, e.conj()] {
            assert!(
                an.poles
                    .iter()
                    .any(|p| (C64::new(p.re, p.im) - z).norm() < 1e-9),
                "{z}"
            );
        }
    }
    assert!(an.stable);
}

#[test]
fn pid_loop_without_extra_integrator_has_no_finite_gain_margin_not_python_controls_zero() {
    // C·G with the forward derivative (as the anchor writes it: C improper, C·G biproper).
    // python-control margin(): gm = 2.8175872735853527e-12 at ω = 0 — spurious: the loop
    // is stable for every K up to 1e4 (anchor gain_check). pm = 71.39220817519151° at
    // 50.08868790946548 rad/s is right.
    let (kp, ki, kd) = GAINS;
    let num_c = Poly::from_descending(&[kd / TS, kp - 2.0 * kd / TS, kd / TS - kp + ki * TS]);
    let c = Tf::new(num_c, Poly::from_descending(&[1.0, -1.0]), TS).unwrap();
    let l = c.series(&anchor_plant()).unwrap();
    let m = margins(&l).unwrap();
    assert_eq!(m.gm, None);
    assert!(m.phase_crossovers.is_empty());
    assert!(rel(m.pm.unwrap(), 71.39220817519151) < 1e-9);
    assert!(rel(m.wgc.unwrap(), 50.08868790946548) < 1e-9);
    let p = LocusProblem::of_loop(&l);
    for k in [1e-3, 1.0, 10.0, 100.0, 1e4] {
        assert!(p.is_stable(k));
    }
}

#[test]
fn backward_derivative_pid_margins_match_the_exact_anchor() {
    // kp + ki·Ts/(z−1) + kd·(z−1)/(Ts·z) on the anchor plant (anchor "extra: Cbd*G").
    // python-control margin(): gm = 7.1e-12 at ω = 0 (spurious); exact gm = 3.6323469651993157
    // at z = −1, pm = 52.994536727931916° at 58.59164080787291 rad/s (both tools agree on pm).
    let (kp, ki, kd) = GAINS;
    let pid = Pid::new(PidConfig {
        derivative: Derivative::Backward,
        ..PidConfig::new(kp, ki, kd, TS)
    })
    .unwrap();
    let l = pid.tf().unwrap().series(&anchor_plant()).unwrap();
    let m = margins(&l).unwrap();
    assert!(rel(m.gm.unwrap(), 3.6323469651993157) < 1e-9);
    assert!(rel(m.wpc.unwrap(), PI / TS) < 1e-12);
    assert!(rel(m.pm.unwrap(), 52.994536727931916) < 1e-9);
    assert!(rel(m.wgc.unwrap(), 58.59164080787291) < 1e-9);
    // With the extra integrator: exact anchor gm = 1.5552935140210995 at 28.52275379540212;
    // python-control: gm 1.5580638283094521 (grid), pm 22.053756310409852°.
    let pid = Pid::new(PidConfig {
        derivative: Derivative::Backward,
        ..PidConfig::thesis(kp, ki, kd, TS)
    })
    .unwrap();
    let l = pid.tf().unwrap().series(&anchor_plant()).unwrap();
    let m = margins(&l).unwrap();
    assert!(rel(m.gm.unwrap(), 1.5552935140210995) < 1e-9);
    assert!(rel(m.wpc.unwrap(), 28.52275379540212) < 1e-9);
    assert!(rel(m.pm.unwrap(), 22.053756310409852) < 1e-7);
    assert_gain_crossover(&l, m.wgc.unwrap());
}

#[test]
fn augmented_plant_gain_crossover_that_python_control_misses_is_found() {
    // L1 = Ts/(z−1)·G: python-control margin() returns pm = inf, but |L1| → ∞ at ω → 0 and
    // |L1| = 1 near ω = G(1) = 0.0106 rad/s. Its gm 248.226515 vs exact ku 248.22585974681905.
    let l = Tf::integrator(TS).unwrap().series(&anchor_plant()).unwrap();
    let m = margins(&l).unwrap();
    let w = m.wgc.unwrap();
    assert_gain_crossover(&l, w);
    assert!((w - anchor_plant().dc_gain().unwrap()).abs() < 1e-5);
    assert!(m.pm.unwrap() > 89.9 && m.pm.unwrap() < 90.0);
    assert!(rel(m.gm.unwrap(), 248.22585974681905) < 1e-9);
}

#[test]
fn maximum_sensitivity_is_the_peak_of_a_dense_grid() {
    let (kp, ki, kd) = GAINS;
    for (der, extra) in [
        (Derivative::Backward, false),
        (Derivative::Backward, true),
        (Derivative::Forward, true),
    ] {
        let cfg = PidConfig {
            derivative: der,
            extra_integrator: extra,
            ..PidConfig::new(kp, ki, kd, TS)
        };
        let l = Pid::new(cfg)
            .unwrap()
            .tf()
            .unwrap()
            .series(&anchor_plant())
            .unwrap();
        let m = margins(&l).unwrap();
        let s = l.sensitivity().unwrap();
        // Dense grid, then a finer one around its peak (the peak is ~0.007 rad wide).
        let at = |th: f64| s.eval(C64::from_polar(1.0, th)).norm();
        let n = 200_000;
        let (mut g, mut tg) = (0.0, 0.0);
        for i in 0..=n {
            let th = PI * i as f64 / n as f64;
            if at(th) > g {
                (g, tg) = (at(th), th);
            }
        }
        let h = PI / n as f64;
        for i in 0..=20_000 {
            let th = (tg - h + 2.0 * h * i as f64 / 20_000.0).clamp(0.0, PI);
            g = g.max(at(th));
        }
        let ms = m.ms.unwrap();
        assert!(ms >= g * (1.0 - 1e-10), "exact {ms} below grid {g}");
        assert!(rel(ms, g) < 1e-9, "exact {ms} vs grid {g}");
        let at_w = s.freq_response(m.wms.unwrap()).norm();
        assert!(
            rel(at_w, ms) < 1e-10,
            "{der:?} {extra}: |S(wms)| = {at_w} vs {ms}"
        );
    }
}
