//! The generated C controller is the simulated controller: compiled with the system C
//! compiler (`cc`), driven with the same reference and measurement sequences, it returns the
//! same u_k as `Pid::step` to 1e-12 (in practice bit for bit), for the thesis form and for
//! variants with limits, clamping, back-calculation, dead-band, filtered derivative,
//! backward/trapezoidal integrators and a bumpless start.
#![allow(clippy::unwrap_used)]

mod common;

use std::process::Command;

use softpid::control::{AntiWindup, Derivative, Integrator, Pid, PidConfig};
use softpid::report::ccode::c_source;

fn cc_available() -> bool {
    Command::new("cc")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// r, y test signals: a ramp with flips and a noisy, lagging "measurement".
fn signal(n: usize) -> Vec<(f64, f64)> {
    let mut y = 0.0;
    (0..n)
        .map(|k| {
            let t = k as f64 * 0.01;
            let r = 0.1 * (t % 10.0 - 5.0).abs() + 0.3 * (7.0 * t).sin();
            y += 0.08 * (r - y) + 0.01 * ((k * 7919 % 101) as f64 / 101.0 - 0.5);
            (r, y)
        })
        .collect()
}

fn check(cfg: PidConfig, bumpless: Option<(f64, f64)>) {
    let dir = tempfile::tempdir().unwrap();
    let exe = common::compile_controller(dir.path(), &c_source(&cfg, "test"));
    let sig = signal(3000);
    let c_u = common::run_controller(&exe, bumpless, &sig);
    let mut pid = Pid::new(cfg.clone()).unwrap();
    if let Some((u0, e0)) = bumpless {
        pid.reset_bumpless(u0, e0);
    }
    assert_eq!(c_u.len(), sig.len());
    let mut saturated = 0;
    for (k, ((r, y), cu)) in sig.iter().zip(&c_u).enumerate() {
        let u = pid.step(*r, *y);
        if let Some((lo, hi)) = cfg.limits
            && (u == lo || u == hi)
        {
            saturated += 1;
        }
        assert!(
            (u - cu).abs() <= 1e-12 * u.abs().max(1.0),
            "{cfg:?}: sample {k}: Rust u = {u}, C u = {cu}"
        );
    }
    if cfg.limits.is_some() {
        assert!(
            saturated > 0,
            "the test signal should drive {cfg:?} into its limits"
        );
    }
}

#[test]
fn generated_c_matches_the_rust_pid_on_a_test_signal() {
    if !common::tool_present_or_skip(
        cc_available(),
        "the C compiler `cc`",
        "the generated C was not compiled (apt-get install gcc)",
    ) {
        return;
    }
    // The thesis controller (forward Euler, forward derivative on the extra integrator).
    check(PidConfig::thesis(2.0, 10.0, 0.05, 0.01), None);
    check(PidConfig::thesis(2.0, 10.0, 0.05, 0.01), Some((27.5, 0.0)));
    // Limits with clamping, backward derivative, backward integrator.
    check(
        PidConfig {
            integrator: Integrator::BackwardEuler,
            limits: Some((-0.5, 0.6)),
            anti_windup: AntiWindup::Clamping,
            ..PidConfig::new(3.0, 8.0, 0.02, 0.01)
        },
        Some((0.1, 0.05)),
    );
    // Filtered derivative, trapezoidal integrator, back-calculation, dead-band.
    check(
        PidConfig {
            integrator: Integrator::Trapezoidal,
            derivative: Derivative::Filtered { n: 80.0 },
            limits: Some((-0.4, 0.4)),
            anti_windup: AntiWindup::BackCalculation { tt: 0.3 },
            dead_band: 0.002,
            ..PidConfig::new(2.5, 6.0, 0.01, 0.01)
        },
        None,
    );
    // Extra integrator with limits and back-calculation into w.
    check(
        PidConfig {
            limits: Some((-0.05, 0.08)),
            anti_windup: AntiWindup::BackCalculation { tt: 0.1 },
            ..PidConfig::thesis(4.0, 12.0, 0.03, 0.01)
        },
        None,
    );
    // Extra integrator with clamping and a negative gain sign.
    check(
        PidConfig {
            limits: Some((-0.05, 0.05)),
            anti_windup: AntiWindup::Clamping,
            ..PidConfig::thesis(-1.5, -4.0, 0.0, 0.01)
        },
        None,
    );
}

#[test]
fn generated_c_of_the_example_session_controller_matches_the_rust_pid_through_its_limits() {
    if !common::tool_present_or_skip(
        cc_available(),
        "the C compiler `cc`",
        "the generated C was not compiled (apt-get install gcc)",
    ) {
        return;
    }
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sessions/example.json"
    ))
    .unwrap();
    let (s, _) = softpid::session::Session::from_json_str(&text, "example.json").unwrap();
    let cfg = s.controller.result.unwrap().pid;
    // The shipped controller carries the finger's input range and back-calculation, and the
    // test signal drives it into the lower limit (its feed-forward asks for u < 0 there).
    assert_eq!(cfg.limits, Some((0.0, 40.0)));
    assert!(
        matches!(cfg.anti_windup, AntiWindup::BackCalculation { tt } if tt >= cfg.ts),
        "{:?}",
        cfg.anti_windup
    );
    check(cfg, Some((27.5, 0.0)));
}
