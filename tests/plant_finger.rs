//! The finger simulator against analytic cases and the PyBullet/SoMo reference
//! (`tests/data/reference/finger/`): energy, modal frequencies, static map, step response,
//! PRBS agreement, stiction, determinism and failure reporting.
#![allow(clippy::unwrap_used)]

mod common;

use common::{column, fit_percent, read_table};
use softpid::plant::{Finger, FingerDef, OdeMethod, Plant, PlantError, SimSettings};

/// Replay a reference input logged "held before" (row k holds the input of (t_{k−1}, t_k]):
/// the input applied on [t_k, t_{k+1}) is `u_file[k + 1]`. Returns y and the joint angles at
/// every row.
fn replay_held_before(f: &mut Finger, u_file: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut ch = Vec::new();
    let mut y = Vec::with_capacity(u_file.len());
    let mut q = Vec::with_capacity(u_file.len());
    for k in 0..u_file.len() {
        y.push(f.measure(&mut ch));
        q.push(ch[..f.chain().n].to_vec());
        if k + 1 < u_file.len() {
            f.advance(u_file[k + 1], 0.01).unwrap();
        }
    }
    (y, q)
}

fn frictionless_undamped() -> FingerDef {
    let mut def = FingerDef::default_finger();
    def.set("joints.friction", "0.0").unwrap();
    def.set("environment.link_damping", "false").unwrap();
    def
}

#[test]
fn energy_is_conserved_without_friction_and_damping_over_10_s() {
    // Released at rest from the equilibrium of u = 25 with u = 27.5 applied: the chain
    // oscillates about the equilibrium of 27.5 with gravity acting.
    let def = frictionless_undamped();
    let s = SimSettings::uniform(OdeMethod::ImplicitMidpoint, 5e-5);
    let mut f = Finger::at_rest(&def, &s, 25.0).unwrap();
    f.advance(27.5, 1e-9).unwrap(); // the input acts from here on
    let e0 = f.energy();
    let e_min = Finger::at_rest(&def, &s, 27.5).unwrap().energy();
    let oscillation = e0 - e_min;
    assert!(
        oscillation > 0.1,
        "the test must excite the chain: {oscillation}"
    );
    let mut energies = Vec::new();
    for _ in 0..1000 {
        f.advance(27.5, 0.01).unwrap();
        energies.push(f.energy());
    }
    let max_dev = energies.iter().map(|e| (e - e0).abs()).fold(0.0, f64::max);
    assert!(
        max_dev / e0.abs() < 1e-6,
        "max |E − E0| / |E0| = {:.3e}",
        max_dev / e0.abs()
    );
    // Secular drift: mean energy over the last second against the first second, relative
    // to the oscillation energy (the strict scale).
    let first = energies[..100].iter().sum::<f64>() / 100.0;
    let last = energies[900..].iter().sum::<f64>() / 100.0;
    let drift = (last - first).abs() / oscillation;
    assert!(
        drift < 1e-6,
        "drift over 10 s relative to the oscillation energy: {drift:.3e}"
    );
    // And the bounded fluctuation of this second-order symmetric scheme stays small.
    assert!(
        max_dev / oscillation < 1e-4,
        "{:.3e}",
        max_dev / oscillation
    );
}

/// Magnitude of the Hann-windowed DFT of `x` (sampled at `dt`) at frequency `f`.
fn dft_mag(x: &[f64], dt: f64, f: f64) -> f64 {
    let n = x.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    let mean = x.iter().sum::<f64>() / n;
    for (k, &v) in x.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1.0)).cos();
        let ph = 2.0 * std::f64::consts::PI * f * k as f64 * dt;
        re += w * (v - mean) * ph.cos();
        im -= w * (v - mean) * ph.sin();
    }
    (re * re + im * im).sqrt()
}

/// The frequency of the largest DFT magnitude within [lo, hi] (grid then golden section).
fn peak_between(x: &[f64], dt: f64, lo: f64, hi: f64) -> f64 {
    let grid = 200;
    let mut best = (lo, 0.0);
    for i in 0..=grid {
        let f = lo + (hi - lo) * i as f64 / grid as f64;
        let m = dft_mag(x, dt, f);
        if m > best.1 {
            best = (f, m);
        }
    }
    let step = (hi - lo) / grid as f64;
    let (mut a, mut b) = (best.0 - step, best.0 + step);
    let g = 0.618_033_988_75;
    for _ in 0..60 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if dft_mag(x, dt, c) > dft_mag(x, dt, d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

#[test]
fn linearised_modal_frequencies_match_free_oscillation_peaks_within_1_percent() {
    let def = frictionless_undamped();
    let modes = Finger::new(&def, &SimSettings::default())
        .unwrap()
        .modal_frequencies_hz(27.5)
        .unwrap();
    // First mode of the SoMo finger at the operating point (README: 6.25 Hz).
    assert!(
        (modes[0] - 6.25).abs() / 6.25 < 0.02,
        "first mode {:.4} Hz",
        modes[0]
    );
    assert!(modes.windows(2).all(|w| w[0] < w[1]));
    // Free oscillation about the equilibrium from a small, seeded initial velocity.
    let s = SimSettings::uniform(OdeMethod::Trapezoidal, 1e-4);
    let mut f = Finger::at_rest(&def, &s, 27.5).unwrap();
    let q0 = f.q().to_vec();
    let v0: Vec<f64> = (0..10)
        .map(|i| 0.02 * ((i * 7 + 3) % 5) as f64 - 0.04)
        .collect();
    f.set_state(&q0, &v0);
    let dt = 0.002;
    let mut tip = Vec::new();
    for _ in 0..5000 {
        tip.push(f.q()[9] - q0[9]);
        f.advance(27.5, dt).unwrap();
    }
    for (i, &fm) in modes.iter().take(3).enumerate() {
        let peak = peak_between(&tip, dt, fm * 0.95, fm * 1.05);
        let rel = (peak - fm).abs() / fm;
        assert!(
            rel < 0.01,
            "mode {}: linearised {fm:.3} Hz, simulated peak {peak:.3} Hz",
            i + 1
        );
    }
}

#[test]
fn static_map_matches_pybullet_within_1_percent_or_0_005_cm() {
    let t = read_table("finger/steps.csv");
    let us = column(&t, "u");
    let fresh = column(&t, "y_fresh");
    let def = FingerDef::default_finger();
    for (&u, &y_ref) in us.iter().zip(&fresh) {
        // Frictionless static equilibrium.
        let f = Finger::at_rest(&def, &SimSettings::default(), u).unwrap();
        let y_eq = f.delta_r();
        let tol = (0.01 * y_ref.abs()).max(0.005);
        assert!(
            (y_eq - y_ref).abs() < tol,
            "u = {u}: equilibrium {y_eq}, PyBullet {y_ref}"
        );
        // The same procedure as PyBullet: from straight, 4 s at u, mean of the last 0.5 s.
        let mut f = Finger::new(&def, &SimSettings::default()).unwrap();
        let mut ch = Vec::new();
        let mut last = Vec::new();
        for k in 0..400 {
            f.advance(u, 0.01).unwrap();
            if k >= 350 {
                last.push(f.measure(&mut ch));
            }
        }
        let y_sim = last.iter().sum::<f64>() / last.len() as f64;
        assert!(
            (y_sim - y_ref).abs() < tol,
            "u = {u}: settled {y_sim}, PyBullet {y_ref}"
        );
    }
}

/// Overshoot (%), period of the first oscillation (s) and 2 % settling time (s) of a step
/// response y sampled at dt, from y[0] to the final value (mean of the last 0.2 s).
fn step_character(y: &[f64], dt: f64) -> (f64, f64, f64) {
    let n = y.len();
    let y_end = y[n - 20..].iter().sum::<f64>() / 20.0;
    let span = y_end - y[0];
    let (kmax, ymax) = y
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |b, (k, &v)| if v > b.1 { (k, v) } else { b });
    let overshoot = 100.0 * (ymax - y_end) / span;
    // Next local maximum after the first peak gives the period.
    let mut k2 = kmax + 2;
    while k2 + 1 < n && !(y[k2] >= y[k2 - 1] && y[k2] >= y[k2 + 1] && y[k2] > y_end) {
        k2 += 1;
    }
    let period = (k2 - kmax) as f64 * dt;
    let band = 0.02 * span.abs();
    let last_out = y
        .iter()
        .rposition(|v| (v - y_end).abs() > band)
        .unwrap_or(0);
    let settling = (last_out + 1) as f64 * dt;
    (overshoot, period, settling)
}

#[test]
fn step_25_to_30_matches_the_pybullet_overshoot_period_and_settling() {
    let t = read_table("finger/step_response.csv");
    let y_ref = column(&t, "y");
    let (os_ref, per_ref, ts_ref) = step_character(&y_ref, 0.01);
    // The reference file itself has the character the README states.
    assert!(
        (os_ref - 58.0).abs() < 2.0 && (per_ref - 0.16).abs() < 0.011,
        "{os_ref} {per_ref}"
    );
    let def = FingerDef::default_finger();
    let mut f = Finger::new(&def, &SimSettings::default()).unwrap();
    for _ in 0..500 {
        f.advance(25.0, 0.01).unwrap();
    }
    let mut ch = Vec::new();
    let mut y = Vec::new();
    for _ in 0..y_ref.len() {
        y.push(f.measure(&mut ch));
        f.advance(30.0, 0.01).unwrap();
    }
    let (os, per, ts) = step_character(&y, 0.01);
    assert!(
        (os - 58.0).abs() <= 5.0,
        "overshoot {os:.1} % (PyBullet {os_ref:.1} %)"
    );
    assert!(
        (per - 0.160).abs() / 0.160 <= 0.03 + 1e-9,
        "period {per:.3} s (PyBullet {per_ref:.3} s)"
    );
    assert!(
        (ts - 0.52).abs() / 0.52 <= 0.15,
        "settling {ts:.2} s (PyBullet {ts_ref:.2} s)"
    );
    // The state at the step instant differs by ~0.005 cm (friction keeps the path history).
    assert!(
        fit_percent(&y_ref, &y) > 90.0,
        "step fit {:.2} %",
        fit_percent(&y_ref, &y)
    );
}

#[test]
fn prbs_seed1_at_default_settings_agrees_with_pybullet() {
    let t = read_table("finger/prbs_seed1.csv");
    let (u, y_ref) = (column(&t, "u"), column(&t, "y"));
    let mut f = Finger::new(&FingerDef::default_finger(), &SimSettings::default()).unwrap();
    let (y, _) = replay_held_before(&mut f, &u);
    let fit_prbs = fit_percent(&y_ref[250..], &y[250..]);
    let fit_all = fit_percent(&y_ref, &y);
    assert!(fit_prbs >= 97.0, "fit for t ≥ 2.5 s: {fit_prbs:.2} %");
    assert!(fit_all >= 90.0, "fit over the whole record: {fit_all:.2} %");
}

#[test]
fn prbs_seed1_at_the_fine_setting_agrees_with_pybullet_in_output_and_every_joint() {
    let t = read_table("finger/prbs_seed1_q.csv");
    let (u, y_ref) = (column(&t, "u"), column(&t, "y"));
    let mut f = Finger::new(&FingerDef::default_finger(), &SimSettings::fine()).unwrap();
    let (y, q) = replay_held_before(&mut f, &u);
    let fit_prbs = fit_percent(&y_ref[250..], &y[250..]);
    assert!(fit_prbs >= 99.5, "fit for t ≥ 2.5 s: {fit_prbs:.2} %");
    for j in 0..10 {
        let qr = column(&t, &format!("q{}", j + 1));
        let qs: Vec<f64> = q.iter().map(|r| r[j]).collect();
        let fj = fit_percent(&qr[250..], &qs[250..]);
        assert!(fj >= 97.0, "joint q{}: fit {fj:.2} %", j + 1);
    }
}

#[test]
fn delta_r_of_the_reference_joint_angles_reproduces_the_reference_output() {
    let t = read_table("finger/prbs_seed1_q.csv");
    let f = Finger::new(&FingerDef::default_finger(), &SimSettings::default()).unwrap();
    let y_ref = column(&t, "y");
    for (k, row) in t.1.iter().enumerate() {
        let y = f.chain().delta_r(&row[3..13]);
        // The file stores 12 significant digits.
        assert!(
            (y - y_ref[k]).abs() < 1e-9 * (1.0 + y_ref[k].abs()),
            "row {k}: {y} vs {}",
            y_ref[k]
        );
    }
}

#[test]
fn stiction_holds_the_chain_still_and_motion_stops_without_chatter() {
    let def = FingerDef::default_finger();
    // At rest at u = 27.5, a nudge of the input below the friction bound moves nothing.
    let mut f = Finger::at_rest(&def, &SimSettings::default(), 27.5).unwrap();
    let q0 = f.q().to_vec();
    for _ in 0..200 {
        f.advance(27.8, 0.01).unwrap();
        assert!(f.qd().iter().all(|&v| v == 0.0));
    }
    assert_eq!(f.q(), q0.as_slice());
    // After a step the finger comes to a complete stop and stays stopped.
    let mut f = Finger::at_rest(&def, &SimSettings::default(), 25.0).unwrap();
    let mut moving_after = 0.0;
    for k in 0..400 {
        f.advance(30.0, 0.01).unwrap();
        if f.qd().iter().any(|&v| v != 0.0) {
            moving_after = (k + 1) as f64 * 0.01;
        }
    }
    assert!(moving_after < 3.0, "still moving at {moving_after} s");
    let (_, _, fallbacks) = f.counters();
    assert_eq!(
        fallbacks, 0,
        "the active-set friction solver never needed its fallback"
    );
}

#[test]
fn every_finger_in_assets_loads_and_simulates() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/fingers");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let def = FingerDef::load(&path).unwrap();
        let mut f = Finger::new(&def, &SimSettings::default()).unwrap();
        for k in 0..300 {
            f.advance(if (k / 10) % 2 == 0 { 25.0 } else { 30.0 }, 0.01)
                .unwrap();
            assert!(f.delta_r().is_finite());
        }
        let modes = f.modal_frequencies_hz(27.5).unwrap();
        assert!(
            modes[0] > 1.0 && modes[0] < 50.0,
            "{}: {:?}",
            def.name,
            modes
        );
        names.push(def.name);
    }
    names.sort();
    assert_eq!(names, ["somo-finger", "stiff-short", "tip-mass"]);
}

#[test]
fn a_tip_mass_lowers_the_first_mode_and_adds_gravity_droop() {
    let base = FingerDef::default_finger();
    let mut heavy = base.clone();
    heavy.set("tip.mass", "0.005").unwrap();
    let fb = Finger::at_rest(&base, &SimSettings::default(), 0.0).unwrap();
    let fh = Finger::at_rest(&heavy, &SimSettings::default(), 0.0).unwrap();
    assert!(
        fh.delta_r() < fb.delta_r() - 0.01,
        "{} vs {}",
        fh.delta_r(),
        fb.delta_r()
    );
    let mb = fb.modal_frequencies_hz(27.5).unwrap()[0];
    let mh = fh.modal_frequencies_hz(27.5).unwrap()[0];
    assert!(mh < 0.9 * mb, "{mh} vs {mb}");
}

#[test]
fn simulation_is_deterministic_and_noise_is_seeded() {
    let run = |def: &FingerDef| {
        let mut f = Finger::new(def, &SimSettings::default()).unwrap();
        let mut ch = Vec::new();
        (0..300)
            .map(|k| {
                let y = f.measure(&mut ch);
                f.advance(if k % 7 < 3 { 25.0 } else { 30.0 }, 0.01)
                    .unwrap();
                y
            })
            .collect::<Vec<f64>>()
    };
    let def = FingerDef::default_finger();
    let a = run(&def);
    assert_eq!(a, run(&def), "bit-identical reruns");
    let mut noisy = def.clone();
    noisy.set("measurement.noise_std", "0.01").unwrap();
    noisy.set("measurement.noise_seed", "5").unwrap();
    let b = run(&noisy);
    assert_eq!(b, run(&noisy));
    let diff: Vec<f64> = a.iter().zip(&b).map(|(x, y)| y - x).collect();
    let sd = (diff.iter().map(|d| d * d).sum::<f64>() / diff.len() as f64).sqrt();
    assert!((sd - 0.01).abs() < 0.0015, "noise std {sd}");
    noisy.set("measurement.noise_seed", "6").unwrap();
    assert_ne!(b, run(&noisy));
}

#[test]
fn saturation_clamps_the_input_and_the_pressure_lag_slows_the_response() {
    let mut sat = FingerDef::default_finger();
    sat.set("actuation.u_max", "28.0").unwrap();
    sat.set("actuation.u_min", "0.0").unwrap();
    let mut a = Finger::at_rest(&sat, &SimSettings::default(), 25.0).unwrap();
    let mut b = a.clone();
    for _ in 0..50 {
        a.advance(40.0, 0.01).unwrap();
        b.advance(28.0, 0.01).unwrap();
    }
    assert_eq!(a.q(), b.q());
    let mut lag = FingerDef::default_finger();
    lag.set("actuation.lag", "0.05").unwrap();
    let mut fast =
        Finger::at_rest(&FingerDef::default_finger(), &SimSettings::default(), 25.0).unwrap();
    let mut slow = Finger::at_rest(&lag, &SimSettings::default(), 25.0).unwrap();
    let y0 = fast.delta_r();
    for _ in 0..3 {
        fast.advance(30.0, 0.01).unwrap();
        slow.advance(30.0, 0.01).unwrap();
    }
    assert!(slow.delta_r() - y0 < 0.5 * (fast.delta_r() - y0));
    // The lag's state is exact: after 5 time constants p is within e⁻⁵ of the input.
    for _ in 0..25 {
        slow.advance(30.0, 0.01).unwrap();
    }
    assert!((slow.pressure() - 30.0).abs() < 5.0 * (-5.0f64).exp() + 1e-12);
}

#[test]
fn symplectic_euler_is_kept_within_its_stability_limit() {
    // Asked for 2 ms (beyond 2/ω_max ≈ 0.49 ms), the sub-step is cut to 1/ω_max.
    let s = SimSettings::uniform(OdeMethod::SymplecticEuler, 2e-3);
    let mut f = Finger::new(&FingerDef::default_finger(), &s).unwrap();
    let wmax = 2.0 * std::f64::consts::PI * f.modal_frequencies_hz(0.0).unwrap()[9];
    assert!((f.sub_steps().0 - 1.0 / wmax).abs() < 1e-12);
    for _ in 0..300 {
        f.advance(27.5, 0.01).unwrap();
    }
    assert!((f.delta_r() - 1.27).abs() < 0.1, "{}", f.delta_r());
}

#[test]
fn a_folding_chain_reports_divergence_instead_of_nan() {
    // An input far beyond the finger's range drives every joint past a full turn (on a
    // finger without an input range, which would clamp it).
    let mut def = FingerDef::default_finger();
    def.actuation.u_min = None;
    def.actuation.u_max = None;
    let mut f = Finger::new(&def, &SimSettings::default()).unwrap();
    let mut outcome = Ok(());
    for _ in 0..500 {
        outcome = f.advance(5000.0, 0.01);
        if outcome.is_err() {
            break;
        }
    }
    assert!(
        matches!(outcome, Err(PlantError::Diverged { .. })),
        "{outcome:?}"
    );
    assert!(matches!(
        f.advance(f64::NAN, 0.01),
        Err(PlantError::BadInput(_))
    ));
}

/// Agreement on fingers and seeds beyond `tests/data/reference` (`tests/data/reference/pybullet/`, made with
/// the peers' PyBullet script; see its README).
fn agreement(finger: Option<&str>, file: &str, settings: &SimSettings) -> (f64, f64, Vec<f64>) {
    let path = common::reference(&format!("pybullet/{file}"));
    let text = std::fs::read_to_string(path).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let def = match finger {
        Some(f) => {
            FingerDef::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(f)).unwrap()
        }
        None => FingerDef::default_finger(),
    };
    let u: Vec<f64> = rows.iter().map(|r| r[1]).collect();
    let y_ref: Vec<f64> = rows.iter().map(|r| r[2]).collect();
    let mut f = Finger::new(&def, settings).unwrap();
    let (y, q) = replay_held_before(&mut f, &u);
    let joints = (0..def.links.count)
        .map(|j| {
            let a: Vec<f64> = rows[250..].iter().map(|r| r[3 + j]).collect();
            let b: Vec<f64> = q[250..].iter().map(|r| r[j]).collect();
            fit_percent(&a, &b)
        })
        .collect();
    (
        fit_percent(&y_ref[250..], &y[250..]),
        fit_percent(&y_ref, &y),
        joints,
    )
}

#[test]
fn other_fingers_and_seeds_agree_with_pybullet_at_the_default_settings() {
    for (finger, file) in [
        (None, "somo_prbs_seed2.csv"),
        (
            Some("assets/fingers/stiff-short.toml"),
            "stiff_short_prbs_seed1.csv",
        ),
        (
            Some("assets/fingers/tip-mass.toml"),
            "tip_mass_prbs_seed1.csv",
        ),
    ] {
        let (prbs, all, _) = agreement(finger, file, &SimSettings::default());
        assert!(prbs >= 97.0, "{file}: fit for t ≥ 2.5 s {prbs:.2} %");
        assert!(all >= 90.0, "{file}: whole-record fit {all:.2} %");
    }
}

#[test]
fn other_fingers_and_seeds_agree_with_pybullet_at_the_fine_setting() {
    for (finger, file, bound) in [
        (None, "somo_prbs_seed2.csv", 99.5),
        (
            Some("assets/fingers/stiff-short.toml"),
            "stiff_short_prbs_seed1.csv",
            99.0,
        ),
        (
            Some("assets/fingers/tip-mass.toml"),
            "tip_mass_prbs_seed1.csv",
            99.5,
        ),
    ] {
        let (prbs, _, joints) = agreement(finger, file, &SimSettings::fine());
        assert!(prbs >= bound, "{file}: fit for t ≥ 2.5 s {prbs:.2} %");
        for (j, fj) in joints.iter().enumerate() {
            assert!(*fj >= 97.0, "{file}: joint q{} fit {fj:.2} %", j + 1);
        }
    }
}

#[test]
fn an_input_dead_time_of_two_samples_shifts_the_response_by_two_samples() {
    // At rest at u = 27.5, a step to 30: with actuation.delay = 0.02 s the finger does the
    // same as without, two samples (0.02 s) later; before that it rests.
    let run = |delay: &str| {
        let mut def = FingerDef::default_finger();
        def.set("actuation.delay", delay).unwrap();
        def.set("actuation.lag", "0.01").unwrap();
        let mut f = Finger::at_rest(&def, &SimSettings::default(), 27.5).unwrap();
        let mut ch = Vec::new();
        (0..300)
            .map(|_| {
                let y = f.measure(&mut ch);
                f.advance(30.0, 0.01).unwrap();
                y
            })
            .collect::<Vec<f64>>()
    };
    let (plain, delayed) = (run("0"), run("0.02"));
    for k in 0..3 {
        assert!(
            (delayed[k] - plain[0]).abs() <= 1e-12,
            "still at rest {k} samples in"
        );
    }
    for k in 0..298 {
        assert!(
            (delayed[k + 2] - plain[k]).abs() <= 1e-12,
            "sample {k}: {} vs {}",
            delayed[k + 2],
            plain[k]
        );
    }
    assert!(plain[100] - plain[0] > 0.1, "the step moves the finger");
    // A negative dead time is refused naming the field.
    let mut def = FingerDef::default_finger();
    let e = def.set("actuation.delay", "-0.01").unwrap_err().to_string();
    assert!(e.contains("actuation.delay"), "{e}");
}
