//! The PID object: its difference equation equals its C(z), the closed loop simulated with
//! it equals the closed-loop transfer function (docs/architecture.md §3 timing), invalid
//! configurations are errors, bumpless start, anti-windup and the dead-band.
#![allow(clippy::unwrap_used)]

mod control_common;

use control_common::{anchor_plant, load_model};
use softpid::control::analysis::error_constants;
use softpid::control::response::{closed_loop_response, simulate_loop, thesis_ramp};
use softpid::control::ultimate::ultimate_p_only;
use softpid::control::{
    AntiWindup, C64, ControlError, Derivative, Integrator, Pid, PidConfig, Tf, TuningRule,
};

fn variants() -> Vec<PidConfig> {
    let mut v = Vec::new();
    for integ in [
        Integrator::ForwardEuler,
        Integrator::BackwardEuler,
        Integrator::Trapezoidal,
    ] {
        for (der, extra) in [
            (Derivative::Forward, true),
            (Derivative::Backward, false),
            (Derivative::Backward, true),
            (Derivative::Filtered { n: 40.0 }, false),
            (Derivative::Filtered { n: 40.0 }, true),
        ] {
            v.push(PidConfig {
                integrator: integ,
                derivative: der,
                extra_integrator: extra,
                ..PidConfig::new(2.5, 30.0, 0.04, 0.01)
            });
        }
    }
    v
}

#[test]
fn impulse_response_of_the_difference_equation_equals_the_expansion_of_c() {
    for cfg in variants() {
        for (kp, ki, kd) in [
            (2.5, 30.0, 0.04),
            (1.0, 0.0, 0.0),
            (0.0, 5.0, 0.0),
            (0.7, 0.0, 0.1),
        ] {
            let cfg = PidConfig {
                kp,
                ki,
                kd,
                ..cfg.clone()
            };
            let mut pid = Pid::new(cfg.clone()).unwrap();
            let c = pid.tf().unwrap();
            assert!(c.is_proper(), "{cfg:?}");
            let n = 300;
            let h: Vec<f64> = (0..n)
                .map(|k| pid.step_error(if k == 0 { 1.0 } else { 0.0 }))
                .collect();
            let s = c.series_expansion(n).unwrap();
            let scale = s.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            for (k, (a, b)) in h.iter().zip(&s).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-10 * scale,
                    "{cfg:?} sample {k}: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn thesis_controller_is_the_design_formula() {
    // (kp + ki·Ts/(z−1) + kd·(z−1)/Ts)·Ts/(z−1), evaluated directly.
    let (kp, ki, kd, ts) = (148.95, 1325.45, 4.19, 0.01);
    let c = Pid::new(PidConfig::thesis(kp, ki, kd, ts))
        .unwrap()
        .tf()
        .unwrap();
    for z in [
        C64::new(0.3, 0.4),
        C64::from_polar(1.0, 0.9),
        C64::new(-2.0, 0.5),
    ] {
        let one = C64::new(1.0, 0.0);
        let f = (kp + ki * ts / (z - one) + kd * (z - one) / ts) * ts / (z - one);
        assert!((c.eval(z) - f).norm() <= 1e-12 * f.norm());
    }
    assert_eq!(c.den().degree(), 2);
    assert_eq!(c.relative_degree(), 0);
    // A P-only controller has no integrator pole left.
    let p = Pid::new(PidConfig::new(3.0, 0.0, 0.0, ts))
        .unwrap()
        .tf()
        .unwrap();
    assert_eq!(p.den().degree(), 0);
    assert_eq!(p.num().coeffs(), &[3.0]);
}

#[test]
fn invalid_configurations_are_errors() {
    let ts = 0.01;
    let forward_alone = PidConfig {
        derivative: Derivative::Forward,
        ..PidConfig::new(1.0, 1.0, 0.1, ts)
    };
    assert_eq!(
        Pid::new(forward_alone).unwrap_err(),
        ControlError::ImproperController
    );
    let cases = [
        PidConfig::new(f64::NAN, 1.0, 0.0, ts),
        PidConfig::new(1.0, f64::INFINITY, 0.0, ts),
        PidConfig::new(1.0, 1.0, f64::NEG_INFINITY, ts),
        PidConfig {
            derivative: Derivative::Filtered { n: 0.0 },
            ..PidConfig::new(1.0, 1.0, 0.1, ts)
        },
        PidConfig {
            limits: Some((2.0, 1.0)),
            ..PidConfig::new(1.0, 1.0, 0.0, ts)
        },
        PidConfig {
            anti_windup: AntiWindup::BackCalculation { tt: 0.0 },
            ..PidConfig::new(1.0, 1.0, 0.0, ts)
        },
        PidConfig {
            dead_band: -1.0,
            ..PidConfig::new(1.0, 1.0, 0.0, ts)
        },
    ];
    for c in cases {
        assert!(
            matches!(
                Pid::new(c.clone()),
                Err(ControlError::InvalidParameter { .. })
            ),
            "{c:?}"
        );
    }
    assert!(matches!(
        Pid::new(PidConfig::new(1.0, 1.0, 0.0, 0.0)),
        Err(ControlError::BadSampleTime(_))
    ));
}

#[test]
fn bumpless_start_holds_the_operating_point_without_a_kick() {
    for cfg in variants() {
        let mut pid = Pid::new(cfg.clone()).unwrap();
        pid.reset_bumpless(27.5, 0.0);
        for _ in 0..50 {
            assert!((pid.step(1.3, 1.3) - 27.5).abs() < 1e-12, "{cfg:?}");
        }
        // With a standing error the first output is still exactly u0.
        let mut pid = Pid::new(cfg.clone()).unwrap();
        pid.reset_bumpless(27.5, 0.2);
        assert!((pid.step_error(0.2) - 27.5).abs() < 1e-12, "{cfg:?}");
    }
}

/// PI, kp = ki = 1, limits ±1: 100 samples of e = 10 (saturated), then e = −0.5.
fn after_windup(aw: AntiWindup) -> (Vec<f64>, Vec<f64>) {
    let cfg = PidConfig {
        limits: Some((-1.0, 1.0)),
        anti_windup: aw,
        ..PidConfig::new(1.0, 1.0, 0.0, 0.01)
    };
    let mut pid = Pid::new(cfg).unwrap();
    let during: Vec<f64> = (0..100).map(|_| pid.step_error(10.0)).collect();
    let after: Vec<f64> = (0..20).map(|_| pid.step_error(-0.5)).collect();
    (during, after)
}

#[test]
fn anti_windup_lets_the_output_leave_the_limit_at_once() {
    let (d0, a0) = after_windup(AntiWindup::None);
    let (d1, a1) = after_windup(AntiWindup::Clamping);
    let (d2, a2) = after_windup(AntiWindup::BackCalculation { tt: 1.0 });
    for u in d0
        .iter()
        .chain(&d1)
        .chain(&d2)
        .chain(&a0)
        .chain(&a1)
        .chain(&a2)
    {
        assert!((-1.0..=1.0).contains(u));
    }
    assert!(d0.iter().chain(&d1).chain(&d2).all(|u| *u == 1.0));
    // No anti-windup: I = 100·0.01·10 = 10 keeps u at the limit long after e changed sign.
    assert!(a0.iter().all(|u| *u == 1.0));
    // Clamping: the integrator never moved, u = kp·e = −0.5 immediately.
    assert!((a1[0] + 0.5).abs() < 1e-12);
    // Back-calculation (Tt = 1 s): I converged part of the way to (e·ki·Tt + 1 − kp·e)/ki = 1,
    // I_100 = 1 − 0.99¹⁰⁰ = 0.634, so u = −0.5 + 0.634 (unsaturated).
    let expected = -0.5 + (1.0 - 0.99f64.powi(100));
    assert!((a2[0] - expected).abs() < 1e-9, "{}", a2[0]);
}

#[test]
fn dead_band_stops_integration_for_small_errors_only() {
    let cfg = PidConfig {
        dead_band: 0.1,
        ..PidConfig::new(2.0, 5.0, 0.0, 0.01)
    };
    let mut pid = Pid::new(cfg.clone()).unwrap();
    let u: Vec<f64> = (0..100).map(|_| pid.step_error(0.05)).collect();
    assert!(u.iter().all(|x| (x - 0.1).abs() < 1e-15));
    let mut pid = Pid::new(cfg).unwrap();
    let u: Vec<f64> = (0..100).map(|_| pid.step_error(0.2)).collect();
    // Forward Euler: u_k = 2·0.2 + 5·0.01·0.2·k.
    assert!((u[99] - (0.4 + 5.0 * 0.01 * 0.2 * 99.0)).abs() < 1e-12);
}

#[test]
fn closed_loop_with_the_pid_difference_equation_equals_the_transfer_function() {
    // docs/architecture.md §3: u_k from y_k and r_k, held until t_{k+1}; the loop analysed is C·G.
    let r = thesis_ramp(0.01);
    for name in ["armax2", "arx2", "armax4"] {
        let g = Tf::from_model(&load_model(name)).unwrap();
        let up = ultimate_p_only(&g, true).unwrap().unwrap();
        let zn = TuningRule::ZnPid.gains(up.ku, up.pu.unwrap()).unwrap();
        for cfg in [
            PidConfig::thesis(zn.kp, zn.ki, zn.kd, 0.01),
            PidConfig {
                derivative: Derivative::Filtered { n: 50.0 },
                ..PidConfig::thesis(zn.kp, zn.ki, zn.kd, 0.01)
            },
            PidConfig {
                integrator: Integrator::Trapezoidal,
                ..PidConfig::new(0.3 * zn.kp, 0.1 * zn.ki, 0.0, 0.01)
            },
        ] {
            let mut pid = Pid::new(cfg.clone()).unwrap();
            let l = pid.tf().unwrap().series(&g).unwrap();
            let y_tf = closed_loop_response(&l, &r).unwrap();
            let run = simulate_loop(&mut pid, &g, &r).unwrap();
            let scale = y_tf.iter().fold(1e-3f64, |m, x| m.max(x.abs()));
            assert_eq!(run.y.len(), r.len());
            for (k, (a, b)) in run.y.iter().zip(&y_tf).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-9 * scale,
                    "{name} {cfg:?} k = {k}: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn direct_feedthrough_plant_is_rejected_as_an_algebraic_loop() {
    let g = Tf::new(
        softpid::control::Poly::new(vec![0.1, 0.2]),
        softpid::control::Poly::new(vec![-0.9, 1.0]),
        0.01,
    )
    .unwrap();
    let mut pid = Pid::new(PidConfig::new(1.0, 1.0, 0.0, 0.01)).unwrap();
    assert_eq!(
        simulate_loop(&mut pid, &g, &[1.0]).unwrap_err(),
        ControlError::AlgebraicLoop
    );
}

fn long_ramp(n: usize, slope: f64, ts: f64) -> Vec<f64> {
    (0..n).map(|k| slope * k as f64 * ts).collect()
}

#[test]
fn type_one_loop_ramp_error_converges_to_slope_over_kv() {
    // The baseline: ZN PI from the P-only ultimate point of ARX(2,2) (crossing at z = −1).
    let g = Tf::from_model(&load_model("arx2")).unwrap();
    let up = ultimate_p_only(&g, false).unwrap().unwrap();
    let pi = TuningRule::ZnPi.gains(up.ku, up.pu.unwrap()).unwrap();
    let mut pid = Pid::new(PidConfig::new(pi.kp, pi.ki, 0.0, 0.01)).unwrap();
    let l = pid.tf().unwrap().series(&g).unwrap();
    let k = error_constants(&l, 1e-9).unwrap();
    assert_eq!(k.loop_type, 1);
    // Kv = lim (z−1)·C·G/ts = ki·G(1) for the forward-Euler PI.
    let kv = k.kv.unwrap();
    assert!((kv - pi.ki * g.dc_gain().unwrap()).abs() <= 1e-9 * kv);
    let r = long_ramp(2000, 0.1, 0.01);
    let run = simulate_loop(&mut pid, &g, &r).unwrap();
    let e_end = *run.e.last().unwrap();
    assert!((e_end - 0.1 / kv).abs() < 1e-6, "{e_end} vs {}", 0.1 / kv);
    assert!((k.ramp_error(0.1).unwrap() - 0.1 / kv).abs() < 1e-15);
}

#[test]
fn type_two_loop_ramp_error_converges_to_zero() {
    let g = Tf::from_model(&load_model("armax2")).unwrap();
    let up = ultimate_p_only(&g, true).unwrap().unwrap();
    let zn = TuningRule::ZnPid.gains(up.ku, up.pu.unwrap()).unwrap();
    let mut pid = Pid::new(PidConfig::thesis(zn.kp, zn.ki, zn.kd, 0.01)).unwrap();
    let l = pid.tf().unwrap().series(&g).unwrap();
    let k = error_constants(&l, 1e-9).unwrap();
    assert_eq!(k.loop_type, 2);
    assert_eq!(k.ramp_error(0.1), Some(0.0));
    let r = long_ramp(3000, 0.1, 0.01);
    let run = simulate_loop(&mut pid, &g, &r).unwrap();
    assert!(run.e.last().unwrap().abs() < 1e-6);
}

#[test]
fn anchor_plant_pid_loops_match_python_control_forced_response() {
    // python-control 0.10.2 forced_response of feedback(C·Ts/(z−1)·G, 1) to the 30 s
    // triangle (the peer script `control_anchor.py` (tests/data/reference/README.md) gains), y[100], y[1000], y[3000].
    let g = anchor_plant();
    let pid = Pid::new(PidConfig::thesis(148.95, 1325.45, 4.19, 0.01)).unwrap();
    let l = pid.tf().unwrap().series(&g).unwrap();
    let y = closed_loop_response(&l, &thesis_ramp(0.01)).unwrap();
    for (k, v) in [
        (100, 0.1064247978382156),
        (1000, -0.0008449121184926315),
        (3000, -0.0008248133916814096),
    ] {
        assert!((y[k] - v).abs() < 1e-9, "y[{k}] = {} vs {v}", y[k]);
    }
    let r = thesis_ramp(0.01);
    let rmse =
        (r.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / r.len() as f64).sqrt();
    assert!((rmse - 0.012888909254547864).abs() < 1e-9);
}

#[test]
fn clamping_also_freezes_the_extra_integrator() {
    // Thesis form with limits ±1: 100 samples of e = 10, then e = −1. Without anti-windup
    // both integrators (w and I) wind up and u stays at the limit for many samples.
    let run = |aw: AntiWindup| -> usize {
        let cfg = PidConfig {
            limits: Some((-1.0, 1.0)),
            anti_windup: aw,
            ..PidConfig::thesis(1.0, 1.0, 0.01, 0.01)
        };
        let mut pid = Pid::new(cfg).unwrap();
        for _ in 0..100 {
            pid.step_error(10.0);
        }
        (0..10_000)
            .position(|_| pid.step_error(-1.0) < 1.0)
            .unwrap_or(10_000)
    };
    let free = run(AntiWindup::None);
    let clamped = run(AntiWindup::Clamping);
    let back = run(AntiWindup::BackCalculation { tt: 0.1 });
    println!(
        "samples at the limit after the error changed sign: none {free}, clamping {clamped}, back-calculation {back}"
    );
    assert!(free > 50, "{free}");
    assert!(
        clamped < free / 5 && back < free / 5,
        "free {free}, clamped {clamped}, back {back}"
    );
}

#[test]
fn discretisation_and_anti_windup_names_read_back_as_the_same_scheme() {
    use softpid::control::{AntiWindup, Derivative, Integrator};
    for name in Derivative::KIND_NAMES {
        let d = Derivative::from_kind_name(name, 50.0).unwrap();
        assert_eq!(d.kind_name(), name);
    }
    assert_eq!(
        Derivative::from_kind_name("filtered", 50.0),
        Some(Derivative::Filtered { n: 50.0 })
    );
    for name in AntiWindup::NAMES {
        assert_eq!(AntiWindup::from_name(name, 0.2).unwrap().name(), name);
    }
    assert_eq!(
        AntiWindup::from_name("back-calculation", 0.2),
        Some(AntiWindup::BackCalculation { tt: 0.2 })
    );
    assert_eq!(
        Integrator::from_name("trapezoidal"),
        Some(Integrator::Trapezoidal)
    );
    assert!(
        Integrator::NAMES
            .iter()
            .all(|n| Integrator::from_name(n).is_some())
    );
    assert_eq!(Derivative::from_kind_name("central", 1.0), None);
    assert_eq!(AntiWindup::from_name("off", 1.0), None);
}
