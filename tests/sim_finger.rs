//! Closed loop on the SoMo finger with the thesis models (tests/data/reference/closedloop, identified on the
//! PyBullet finger): the thesis controller hunts in the hold as on PyBullet, the baseline's
//! ramp error is slope/(ki·g), the candidate choice qualifies on the plant, sweeps keep their
//! order, the hunting detector separates a limit cycle from measurement noise, and the Tune
//! screen's plant preview is the thesis run up to the end of the hold.
#![allow(clippy::unwrap_used, missing_docs)]

mod sim_common;

use sim_common::{model, rel, thesis_models};
use softpid::control::{Pid, PidConfig};
use softpid::plant::{Finger, FingerDef};
use softpid::sim::candidates::{
    baseline_config, default_candidates, evaluate_candidates, zn_pid_extra,
};
use softpid::sim::metrics::{dominant_frequency, hold_check};
use softpid::sim::sweep::{default_variations, grid_5x5};
use softpid::sim::{FingerSetup, Sample, recommend, sweep};

fn setup() -> FingerSetup {
    FingerSetup::new(FingerDef::default_finger())
}

#[test]
fn thesis_controller_tracks_the_ramp_but_hunts_in_the_hold_as_on_pybullet() {
    let s = setup();
    let m = model("armax2");
    let g = zn_pid_extra(&m, "ARMAX(2)").unwrap();
    let pid = Pid::new(PidConfig::thesis(g.kp, g.ki, g.kd, 0.01)).unwrap();
    let ev = s.simulate(&pid, &s.thesis_scenario().unwrap()).unwrap();
    let h = ev.metrics.hold.unwrap();
    println!("RMSE {:.5} hold {h:?}", ev.metrics.main.rmse);
    assert!(ev.metrics.stable);
    // PyBullet: RMSE 0.01455, limit cycle 0.95 Hz ±0.044 cm.
    assert!(rel(ev.metrics.main.rmse, 0.01455) < 0.2);
    assert!(h.hunting);
    assert!((0.7..1.2).contains(&h.freq_y_hz), "{}", h.freq_y_hz);
    assert!(rel(h.amp_y, 0.044) < 0.2, "{}", h.amp_y);
}

/// The Tune screen's plant preview is the thesis scenario's run without its step part: the
/// ramp and hold samples, so the ramp metrics and the hold check, are those of the full run.
#[test]
fn the_plant_preview_is_the_thesis_run_up_to_the_end_of_the_hold() {
    let s = setup();
    let m = model("armax2");
    let g = zn_pid_extra(&m, "ARMAX(2)").unwrap();
    let pid = Pid::new(PidConfig::thesis(g.kp, g.ki, g.kd, 0.01)).unwrap();
    let full = s.simulate(&pid, &s.thesis_scenario().unwrap()).unwrap();
    let preview = s.plant_preview(&pid).unwrap();
    let rest = s.rest_delta_r().unwrap();
    assert_eq!(
        preview,
        s.simulate(&pid, &softpid::sim::preview_scenario(rest))
            .unwrap()
    );
    // 30 s ramp (k = 0 … 3000) and the 10 s hold, no step.
    let n = preview.trace.samples.len();
    assert_eq!(n, 3001 + 1000);
    assert_eq!(preview.trace.samples[..], full.trace.samples[..n]);
    assert_eq!(
        preview.metrics.after_first_flip,
        full.metrics.after_first_flip
    );
    assert_eq!(preview.metrics.hold, full.metrics.hold);
    assert!(preview.metrics.step.is_none());
}

/// A type-1 loop (PI on the finger) follows a ramp of slope v with the error v/(ki·g), where
/// g is the plant's static gain *where the loop is*: the finger's static map ΔR(u) is
/// nonlinear, and over one 0.5 cm ramp segment u moves several units, so the gain at the
/// start u₀ differs from the gain along the ramp by more than 2 %. Each segment's error
/// (mean over its second half) is compared with v/(ki·g) at the segment's own mean input.
/// Measured: against the gain at u₀ the worst segment sat at 1.1–2.1 % depending on
/// last-bit changes of the model (stick–slip makes the ripple's phase sensitive to them);
/// against the local gain it is 0.6–0.9 % for the same changes.
#[test]
fn baseline_ramp_error_on_the_finger_is_slope_over_ki_local_gain_within_two_percent() {
    let s = setup();
    let cfg = baseline_config(&model("arx2"), "ARX(2,2)").unwrap();
    let ki = cfg.ki;
    let ev = s
        .simulate(&Pid::new(cfg).unwrap(), &s.thesis_scenario().unwrap())
        .unwrap();
    let delta_r = |u: f64| Finger::at_rest(&s.def, &s.settings, u).unwrap().delta_r();
    for seg in &ev.metrics.segments[1..] {
        let mid = 0.5 * (seg.start + seg.end);
        let us: Vec<f64> = ev
            .trace
            .samples
            .iter()
            .filter(|q| q.t >= mid && q.t < seg.end)
            .map(|q| q.u)
            .collect();
        let u_mean = us.iter().sum::<f64>() / us.len() as f64;
        // The static gain at the segment's operating point (centred secant over ±0.5 units).
        let g = (delta_r(u_mean + 0.5) - delta_r(u_mean - 0.5)) / 1.0;
        let expected = 0.1 / (ki * g);
        println!("{seg:?} at u = {u_mean:.3}, g = {g:.6}: expected ±{expected}");
        assert!(
            rel(seg.mean_error.abs(), expected) < 0.02,
            "{seg:?} vs {expected}"
        );
    }
    // ...and it diverges after the 0.25 cm step, as on PyBullet.
    let st = ev.metrics.step.unwrap();
    assert!(st.diverged && !st.ok, "{st:?}");
}

#[test]
fn the_recommended_candidate_tracks_to_2e_3_cm_and_passes_every_plant_case() {
    let s = setup();
    let models = thesis_models();
    let ff = s.feed_forward().unwrap();
    let (cands, skipped) = default_candidates(&models, Some(&ff), s.def.input_range());
    assert!(skipped.is_empty(), "{skipped:?}");
    // Every design meets the finger's range 0–40, with back-calculation.
    for c in &cands {
        assert_eq!(c.config.limits, Some((0.0, 40.0)), "{}", c.name);
        assert!(
            matches!(
                c.config.anti_windup,
                softpid::control::AntiWindup::BackCalculation { tt } if tt >= c.config.ts
            ),
            "{}",
            c.name
        );
    }
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let mut res = evaluate_candidates(
        &s,
        &models,
        &cands,
        &s.thesis_scenario().unwrap(),
        &|_, n| {
            assert_eq!(n, cands.len());
            calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        },
    )
    .unwrap();
    assert_eq!(calls.into_inner(), cands.len());
    // Stage 1 alone recommends nothing: a recommendation needs the robust qualification.
    assert_eq!(recommend(&res), None);
    softpid::sim::candidates::qualify_robust(&s, &mut res, &|_, _| {}, &|| false).unwrap();
    for r in &res {
        println!(
            "{:40} {:.5} worst {:.5} {}",
            r.candidate.name,
            r.metrics.after_first_flip.rmse,
            r.worst_rmse(),
            r.verdict().text()
        );
    }
    let best = &res[recommend(&res).expect("a candidate qualifies")];
    let m = &best.metrics;
    assert!(m.stable && m.step_ok() && m.holds_still());
    assert!(
        m.after_first_flip.rmse <= 0.002,
        "nominal RMSE {}",
        m.after_first_flip.rmse
    );
    let robust = best.robust.as_ref().unwrap();
    assert!(robust.passes() && robust.cases.len() == robust.n_cases && robust.n_cases >= 8);
    for c in &robust.cases {
        let r = c.result.as_ref().unwrap();
        assert!(r.thesis.stable, "{}", c.case.name);
        let h = r.thesis.hold.unwrap();
        assert!(
            h.line_ptp() <= 0.005,
            "{}: 2A {}",
            c.case.name,
            h.line_ptp()
        );
        assert!(r.step_down.unwrap().ok && r.step_top.unwrap().ok && r.contact.unwrap().ok);
    }
    // The recommendation has the lowest worst case among the qualifying candidates.
    assert!(
        res.iter()
            .filter(|r| r.qualifies())
            .all(|r| r.worst_rmse() >= best.worst_rmse())
    );
    // The thesis controller hunts and the baseline fails the step: both flagged.
    assert!(res[0].candidate.name == "ZN PID+I ARMAX(2)" && res[0].metrics.hunting());
    assert!(!res[0].qualifies());
    assert!(
        res.iter()
            .filter(|r| r.candidate.baseline)
            .all(|r| !r.metrics.step_ok() && !r.qualifies())
    );
}

#[test]
fn sweep_rows_come_back_in_order_and_match_single_runs() {
    let s = setup();
    let m = model("armax2");
    let g = zn_pid_extra(&m, "ARMAX(2)").unwrap();
    let pid = Pid::new(PidConfig {
        dead_band: 0.002,
        ..PidConfig::thesis(g.kp, g.ki, g.kd, 0.01)
    })
    .unwrap();
    // A short scenario keeps the test quick.
    let sc = softpid::sim::Scenario {
        hold: 2.0,
        step: None,
        ..softpid::sim::Scenario::plain(softpid::sim::Reference::Ramp {
            start: s.rest_delta_r().unwrap(),
            slope: 0.1,
            half_period: 2.0,
            duration: 4.0,
        })
    };
    let vars = default_variations(&s);
    assert_eq!(vars.len(), 13);
    let progress = std::sync::Mutex::new(Vec::new());
    let rows = sweep(
        &s,
        &pid,
        &sc,
        &vars,
        &|d, n| progress.lock().unwrap().push((d, n)),
        &|| false,
    )
    .unwrap();
    let mut p = progress.into_inner().unwrap();
    p.sort_unstable();
    assert_eq!(
        p,
        (1..=vars.len())
            .map(|d| (d, vars.len()))
            .collect::<Vec<_>>()
    );
    for (row, var) in rows.iter().zip(&vars) {
        assert_eq!(&row.variation, var);
        assert!(row.result.is_ok(), "{var:?}: {:?}", row.result);
    }
    // Row 3 is the nominal stiffness: identical to a direct run.
    let direct = s.simulate(&pid, &sc).unwrap().metrics;
    assert_eq!(rows[2].result.as_ref().unwrap(), &direct);
    // Twice the same sweep: bit-identical.
    let again = sweep(&s, &pid, &sc, &vars[..4], &|_, _| {}, &|| false).unwrap();
    assert_eq!(&again[..], &rows[..4]);
    assert_eq!(grid_5x5(&s).len(), 25);
}

#[test]
fn a_cancelled_sweep_stops_its_runs_and_says_cancelled() {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let s = setup();
    let pid = Pid::new(PidConfig::new(1.0, 1.0, 0.0, 0.01)).unwrap();
    let sc = softpid::sim::Scenario::thesis(s.rest_delta_r().unwrap());
    let vars = default_variations(&s);
    // Cancelled from the start: no run gets past its first sample.
    let r = sweep(&s, &pid, &sc, &vars, &|_, _| {}, &|| true);
    assert!(matches!(r, Err(softpid::sim::SimError::Cancelled)), "{r:?}");
    // Cancelled once the first variation is done: the sweep ends cancelled, the runs still in
    // flight stop at their next sample instead of finishing their 50 s.
    let stop = AtomicBool::new(false);
    let finished = AtomicUsize::new(0);
    let r = sweep(
        &s,
        &pid,
        &sc,
        &vars,
        &|_, _| {
            finished.fetch_add(1, Ordering::SeqCst);
            stop.store(true, Ordering::SeqCst);
        },
        &|| stop.load(Ordering::SeqCst),
    );
    assert!(matches!(r, Err(softpid::sim::SimError::Cancelled)));
    assert_eq!(
        finished.load(Ordering::SeqCst),
        vars.len(),
        "every row reports"
    );
}

#[test]
fn invalid_variation_is_reported_in_its_row() {
    let s = setup();
    let pid = Pid::new(PidConfig::new(1.0, 1.0, 0.0, 0.01)).unwrap();
    let sc = softpid::sim::Scenario::plain(softpid::sim::Reference::default_step(1.27, 0.01));
    let v = softpid::sim::Variation::new("bad", &[("joints.stiffness", "-1".to_string())]);
    let rows = sweep(&s, &pid, &sc, &[v], &|_, _| {}, &|| false).unwrap();
    assert!(rows[0].result.is_err());
}

fn samples(y: impl Fn(f64) -> f64) -> Vec<Sample> {
    (0..1000)
        .map(|k| {
            let t = k as f64 * 0.01;
            Sample {
                t,
                r: 0.0,
                y: y(t),
                u: 27.5,
                e: -y(t),
                saturated: false,
            }
        })
        .collect()
}

#[test]
fn hunting_detector_flags_a_limit_cycle_but_not_noise_or_rest() {
    // A 0.95 Hz limit cycle of ±0.02 cm.
    let h = hold_check(
        &samples(|t| 0.02 * (2.0 * std::f64::consts::PI * 0.95 * t).sin()),
        0.01,
    );
    assert!(h.hunting && (h.freq_y_hz - 0.95).abs() < 0.06, "{h:?}");
    // A square-ish stick–slip wave of 0.012 cm peak-to-peak at 1 Hz.
    let h = hold_check(
        &samples(|t| if (t % 1.0) < 0.5 { 0.006 } else { -0.006 }),
        0.01,
    );
    assert!(h.hunting, "{h:?}");
    // White-ish noise with σ = 0.003 cm: peak-to-peak above 0.01 but no dominant line.
    let mut state: u64 = 12345;
    let noise: Vec<f64> = (0..1000)
        .map(|_| {
            let mut s = 0.0;
            for _ in 0..12 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                s += (state >> 11) as f64 / (1u64 << 53) as f64;
            }
            0.003 * (s - 6.0)
        })
        .collect();
    let h = hold_check(&samples(|t| noise[(t / 0.01).round() as usize]), 0.01);
    assert!(h.ptp_y > 0.01 && !h.hunting, "{h:?}");
    // At rest.
    let h = hold_check(&samples(|_| 0.001), 0.01);
    assert!(!h.hunting && h.ptp_y == 0.0);
    let (f, a) = dominant_frequency(&[1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0], 0.01);
    assert!((f - 50.0).abs() < 1e-9 && (a - 2.0).abs() < 1e-9);
}

#[test]
fn dominant_frequency_finds_a_hunting_sinusoid_and_matches_the_direct_dft() {
    // 0.95 Hz, 0.044 cm amplitude (the thesis loop's hunting) plus a weaker 3.2 Hz tone,
    // 5 s at 100 Hz: whole cycles of neither, so leakage is present.
    let x: Vec<f64> = (0..500)
        .map(|k| {
            let t = k as f64 * 0.01;
            0.3 + 0.044 * (2.0 * std::f64::consts::PI * 0.95 * t).sin()
                + 0.01 * (2.0 * std::f64::consts::PI * 3.2 * t + 0.4).cos()
        })
        .collect();
    let (f, a) = dominant_frequency(&x, 0.01);
    assert!((f - 0.95).abs() < 1e-9, "{f}");
    // The direct DFT at that frequency.
    let mean = x.iter().sum::<f64>() / 500.0;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let w = 2.0 * std::f64::consts::PI * 0.95 * 0.01 * k as f64;
        re += (v - mean) * w.cos();
        im -= (v - mean) * w.sin();
    }
    let direct = 2.0 * (re * re + im * im).sqrt() / 500.0;
    assert!((a - direct).abs() < 1e-10, "{a} vs {direct}");
    assert!((a - 0.044).abs() < 0.004, "{a}");
}

#[test]
fn tuning_on_the_plant_scores_strictly_better_than_its_qualified_start() {
    let s = setup();
    let models = thesis_models();
    let ff = s.feed_forward().unwrap();
    let (cands, _) = default_candidates(&models, Some(&ff), None);
    let start = cands
        .iter()
        .find(|c| c.name.starts_with("robust PID Ms 1.4") && c.config.feed_forward.is_some())
        .expect("the robust PID + FF design");
    let set = models.design_set();
    assert_eq!(set.len(), 1 + models.neighbours.len());
    let t = softpid::sim::plant_tune::tune_on_plant(&s, &start.config, &set).unwrap();
    // The start passes every check (a cost below the 1 cm penalty) and the search improves it.
    assert!(t.start_cost < 0.01, "start cost {}", t.start_cost);
    assert!(t.cost < t.start_cost, "{} !< {}", t.cost, t.start_cost);
    assert_eq!(
        softpid::sim::plant_tune::plant_cost(&s, &t.config, &set).unwrap(),
        t.cost,
        "the reported cost is the tuned design's"
    );
    assert!(
        t.config.feed_forward.is_some()
            && t.config.extra_integrator == start.config.extra_integrator
    );
}
