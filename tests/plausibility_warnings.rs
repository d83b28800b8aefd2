//! Plausibility warnings before long work (`softpid::sim::plausibility`): none on the default
//! finger; on an absurd-but-legal finger (joint stiffness 1e9) the warning names the fastest
//! and the first mode, the steps they exceed and the wall time the work will take; the
//! sub-step count behind the estimate is the finger's own; the CLI prints the warning on
//! stderr before it starts work (and does not block: a short run still finishes); the app
//! asks before a job that would warn — no and Esc start nothing, yes starts it, and Esc then
//! cancels it and stops its worker.
#![allow(clippy::unwrap_used)]

mod common;

use common::select;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use softpid::app::{Action, App, Dialog, FieldId, JobKind, Step, Waker};
use softpid::experiment::PrbsDesign;
use softpid::plant::{Finger, FingerDef, OdeMethod, SimSettings};
use softpid::session::Session;
use softpid::sim::plausibility::{LONG_WORK_S, Work, check};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn stiff(k: &str) -> FingerDef {
    let mut d = FingerDef::default_finger();
    d.set("joints.stiffness", k).unwrap();
    d
}

fn experiment() -> Vec<Work> {
    vec![Work::experiment(
        "the experiment",
        &PrbsDesign::default(),
        1,
    )]
}

fn example_session() -> Session {
    Session::load(root().join("sessions/example.json"))
        .unwrap()
        .0
}

#[test]
fn the_default_finger_warns_about_nothing_in_any_step_or_setting() {
    let def = FingerDef::default_finger();
    for settings in [SimSettings::default(), SimSettings::fine()] {
        let p = check(&def, &settings, &experiment());
        assert!(p.warnings.is_empty(), "{:?}", p.warnings);
    }
    // The whole pipeline of `softpid run` (the longest work there is) and each app job.
    let s = example_session();
    use softpid::session::plausibility as work;
    for w in [
        work::pipeline(&s),
        work::experiment(&s),
        work::verification(&s),
        work::simulation(&s, true),
        work::sweep(&s),
    ] {
        let p = work::check(&s, &w);
        assert!(p.warnings.is_empty(), "{:?}", p.warnings);
        assert!(p.estimate_s < LONG_WORK_S, "{}", p.estimate_s);
    }
    let p = work::check(&s, &work::pipeline(&s));
    assert!(
        (3.0..6.0).contains(&p.estimate_s),
        "the default pipeline is estimated at about 4 s: {}",
        p.estimate_s
    );
}

#[test]
fn stiffness_1e9_names_both_modes_the_steps_they_exceed_and_about_22_s_for_the_experiment() {
    let p = check(&stiff("1e9"), &SimSettings::default(), &experiment());
    let (f1, fmax) = p.modes_hz.unwrap();
    assert!((f1 - 14930.15).abs() < 0.1 && (fmax - 1596594.69).abs() < 1.0);
    let text = p.sentence();
    for part in [
        "the finger's fastest mode, 1596595 Hz, is beyond what the 100 µs start step resolves (1592 Hz: symplectic Euler needs ω·h ≤ 1): it steps at 99.7 ns instead (1003× finer)",
        "the finger's first mode, 14930 Hz, is beyond what the 1.25 ms step resolves (6.37 Hz at ω₁·h ≤ 0.05): it steps at 533 ns instead (2345× finer)",
        "the experiment will take about 22.1 s (22.1 million sub-steps for 10.5 s of simulated time)",
    ] {
        assert!(text.contains(part), "missing `{part}` in:\n{text}");
    }
    assert_eq!(p.warnings.len(), 2, "{:?}", p.warnings);
}

#[test]
fn the_estimate_counts_exactly_the_sub_steps_the_finger_takes() {
    // Both phases: 0.3 s of the start scheme, then the main one (stiffness 1e6: 32× and 74×
    // finer than the settings' steps).
    let design = PrbsDesign {
        warmup: 0.3,
        duration: 0.2,
        hold: 0.1,
        ..PrbsDesign::default()
    };
    let def = stiff("1e6");
    let settings = SimSettings::default();
    let p = check(
        &def,
        &settings,
        &[Work::experiment("the experiment", &design, 1)],
    );
    let mut f = Finger::new(&def, &settings).unwrap();
    softpid::experiment::run_design(&mut f, &design, None).unwrap();
    assert_eq!(p.substeps, f.counters().0 as f64);
    assert!(p.warnings[0].contains("(32× finer)") && p.warnings[0].contains("(74× finer)"));
    assert_eq!(p.warnings.len(), 1, "0.1 s of work: no time warning");
}

#[test]
fn an_unrefined_implicit_step_that_misses_the_first_mode_is_called_untrustworthy() {
    // Stiffness 1e4: first mode 47 Hz; the trapezoidal rule at up to 50 ms without
    // mode_phase, so at the 10 ms sample time.
    let settings = SimSettings::uniform(OdeMethod::Trapezoidal, 0.05);
    let p = check(&stiff("1e4"), &settings, &experiment());
    let text = p.sentence();
    assert!(
        text.contains("the finger's first mode, 47.2 Hz, is beyond what the 10 ms step resolves (15.9 Hz at ω₁·h ≤ 1)")
            && text.contains("the trapezoidal rule does not follow that mode and the results are not to be trusted"),
        "{text}"
    );
    // The same step on the SoMo finger (6.17 Hz, ω₁·h = 0.39) is resolved.
    let p = check(&FingerDef::default_finger(), &settings, &experiment());
    assert!(p.warnings.is_empty(), "{:?}", p.warnings);
}

/// Start the binary with `args`, read stderr until a line contains `needle` (at most
/// `secs`), kill it; the stderr lines read.
fn stderr_until(args: &[&str], dir: &Path, needle: &str, secs: u64) -> Vec<String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_softpid"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let end = Instant::now() + Duration::from_secs(secs);
    let mut lines = Vec::new();
    while !lines.iter().any(|l: &String| l.contains(needle)) {
        let left = end.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(l) => lines.push(l),
            Err(_) => break,
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        lines.iter().any(|l| l.contains(needle)),
        "no `{needle}` on stderr within {secs} s: {lines:?}"
    );
    lines
}

#[test]
fn softpid_experiment_on_a_1e9_finger_warns_on_stderr_before_it_simulates() {
    let tmp = tempfile::tempdir().unwrap();
    let t0 = Instant::now();
    let lines = stderr_until(
        &[
            "experiment",
            "--set",
            "joints.stiffness=1e9",
            "--out",
            "x.csv",
        ],
        tmp.path(),
        "will take about",
        20,
    );
    assert!(
        t0.elapsed() < Duration::from_secs(5),
        "the warning comes before the 20 s of work"
    );
    let w: Vec<&String> = lines
        .iter()
        .filter(|l| l.starts_with("warning: "))
        .collect();
    assert!(
        w.iter()
            .any(|l| l.contains("fastest mode, 1596595 Hz") && l.contains("first mode, 14930 Hz")),
        "{lines:?}"
    );
    assert!(
        w.iter().any(|l| l
            .contains("warning: the experiment will take about 22.1 s (22.1 million sub-steps")),
        "{lines:?}"
    );
    assert!(!tmp.path().join("x.csv").exists(), "stopped before writing");
}

#[test]
fn a_short_experiment_on_a_1e9_finger_warns_and_still_runs_to_the_end() {
    let tmp = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_softpid"))
        .args([
            "experiment",
            "--set",
            "joints.stiffness=1e9",
            "--warmup",
            "0.1",
            "--duration",
            "0.2",
            "--out",
            "x.csv",
        ])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning: the finger's fastest mode, 1596595 Hz"),
        "{err}"
    );
    assert!(!err.contains("will take about"), "3 s of work: {err}");
    assert!(tmp.path().join("x.csv").is_file());
}

#[test]
fn softpid_run_and_simulate_on_a_1e9_finger_warn_before_they_start() {
    let tmp = tempfile::tempdir().unwrap();
    let lines = stderr_until(
        &["run", "--set", "joints.stiffness=1e9"],
        tmp.path(),
        "will take about",
        20,
    );
    let t = lines
        .iter()
        .find(|l| l.contains("will take about"))
        .unwrap();
    assert!(
        t.starts_with("warning: the experiment, the plant verification, the simulation with its baseline and the robustness sweep will take about ")
            && t.contains(" h ("),
        "hours: {t}"
    );
    let model = common::closedloop("armax2");
    let lines = stderr_until(
        &[
            "simulate",
            "--set",
            "joints.stiffness=1e9",
            "--model",
            model.to_str().unwrap(),
            "--gains",
            "66.58,816.4,1.357",
            "--extra-integrator",
        ],
        tmp.path(),
        "will take about",
        20,
    );
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("warning: the simulation will take about ")),
        "{lines:?}"
    );
}

/// The app on the default scenario with the joint stiffness typed as 1e9 on the Finger step.
fn stiff_app(dir: &Path, session: Session) -> App {
    let mut a = App::with_session(
        session,
        None,
        root().join("assets/fingers"),
        dir.join("sessions"),
    );
    a.autosave_enabled = false;
    // Without an input range: a ramp on a finger this stiff is beyond any actuator's reach
    // (docs/architecture.md §3.12), and these tests are about the time its sub-steps take.
    a.session.finger.definition.actuation.u_min = None;
    a.session.finger.definition.actuation.u_max = None;
    a.apply(Action::SetField(FieldId::STIFFNESS, "1e9".into()));
    assert_eq!(
        a.session.finger.definition.joints.stiffness.at(0),
        Some(1e9),
        "{:?}",
        a.status
    );
    a
}

fn long_job_dialog(a: &App) -> Option<(JobKind, String)> {
    match &a.dialog {
        Some(Dialog::LongJob { kind, warning }) => Some((*kind, warning.clone())),
        _ => None,
    }
}

#[test]
fn a_long_experiment_asks_first_no_and_esc_start_nothing_yes_starts_it_and_esc_stops_its_worker() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = stiff_app(tmp.path(), Session::default_scenario());
    a.apply(Action::GoTo(Step::Experiment));
    select(&mut a, FieldId::RUN_EXPERIMENT);

    // Enter asks, with the warning; n starts nothing.
    a.apply(Action::Activate);
    let (kind, warning) = long_job_dialog(&a).unwrap();
    assert_eq!(kind, JobKind::Experiment);
    assert!(
        warning.contains("14930 Hz") && warning.contains("about 22.1 s"),
        "{warning}"
    );
    assert!(!a.busy());
    a.apply(Action::Confirm(false));
    assert!(a.dialog.is_none() && !a.busy());
    assert_eq!(a.status.text, "experiment not started");
    // Esc is no as well.
    a.apply(Action::Activate);
    assert!(long_job_dialog(&a).is_some());
    a.apply(Action::Cancel);
    assert!(a.dialog.is_none() && !a.busy());
    assert_eq!(a.status.text, "experiment not started");

    // y starts it, without asking again.
    let wakes = Arc::new(Mutex::new(Vec::<Instant>::new()));
    let log = wakes.clone();
    a.waker = Waker::new(move || log.lock().unwrap().push(Instant::now()));
    a.apply(Action::Activate);
    a.apply(Action::Confirm(true));
    assert!(a.dialog.is_none());
    assert!(a.job(JobKind::Experiment).is_some(), "{:?}", a.status);
    // Running, with progress; then Esc cancels it.
    let end = Instant::now() + Duration::from_secs(30);
    while a
        .job(JobKind::Experiment)
        .is_some_and(|j| j.progress == 0.0)
    {
        assert!(Instant::now() < end, "no progress");
        a.apply(Action::Tick);
        std::thread::sleep(Duration::from_millis(10));
    }
    let cancelled_at = Instant::now();
    a.apply(Action::Cancel);
    assert!(!a.busy());
    assert_eq!(a.status.text, "experiment cancelled");
    assert!(a.session.experiment.dataset.is_none());
    // The worker stops simulating: the rest of the run's ~90 progress reports (one per 1 %
    // of the samples, each still calling the waker) come at once, where a worker left running
    // would send one every 0.15–0.8 s for the next 17 s.
    std::thread::sleep(Duration::from_secs(2));
    let after = wakes
        .lock()
        .unwrap()
        .iter()
        .filter(|t| **t > cancelled_at)
        .count();
    assert!(
        after >= 50,
        "the cancelled worker keeps simulating: {after} reports in 2 s"
    );
    a.apply(Action::Tick);
    assert!(
        a.session.experiment.dataset.is_none(),
        "its result is dropped"
    );
}

#[test]
fn verification_simulation_and_sweep_on_a_1e9_finger_ask_first_and_the_tune_preview_says_why_it_did_not_run()
 {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = stiff_app(tmp.path(), example_session());
    for (step, button, kind) in [
        (Step::Verify, FieldId::RUN_VERIFICATION, JobKind::Verify),
        (Step::Simulate, FieldId::SIM_RUN, JobKind::Simulate),
        (Step::Simulate, FieldId::SIM_SWEEP, JobKind::Sweep),
    ] {
        a.apply(Action::GoTo(step));
        select(&mut a, button);
        a.apply(Action::Activate);
        let (k, warning) =
            long_job_dialog(&a).unwrap_or_else(|| panic!("{kind:?}: no dialog, {:?}", a.status));
        assert_eq!(k, kind);
        assert!(warning.contains("will take about"), "{warning}");
        a.apply(Action::Cancel);
        assert!(!a.busy(), "{kind:?} started");
    }
    // The plant preview starts by itself on Tune: it does not run, and says why.
    a.apply(Action::GoTo(Step::Tune));
    a.apply(Action::Tick);
    assert!(!a.busy());
    let p = a.plant_preview.as_ref().unwrap();
    assert!(
        p.error
            .as_deref()
            .is_some_and(|e| e.starts_with("not run by itself: ") && e.contains("will take about")),
        "{:?}",
        p.error
    );
}

#[test]
fn a_max_speed_live_run_on_a_1e9_finger_stops_within_a_chunk_when_cancelled() {
    let tmp = tempfile::tempdir().unwrap();
    let mut s = example_session();
    // No baseline: the live loop starts at once (the baseline's run comes first otherwise).
    s.simulation.settings.baseline_arx = None;
    let mut a = stiff_app(tmp.path(), s);
    let wakes = Arc::new(Mutex::new(Vec::<Instant>::new()));
    let log = wakes.clone();
    a.waker = Waker::new(move || log.lock().unwrap().push(Instant::now()));
    a.apply(Action::GoTo(Step::Simulate));
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    assert_eq!(long_job_dialog(&a).unwrap().0, JobKind::Simulate);
    a.apply(Action::Confirm(true));
    assert!(a.job(JobKind::Simulate).is_some(), "{:?}", a.status);
    // Max speed: 2000 samples a frame, 35 s of sub-steps on this finger if done in one go.
    a.apply(Action::CycleSpeed);
    a.apply(Action::CycleSpeed);
    let end = Instant::now() + Duration::from_secs(30);
    while a.sim.samples.len() < 20 {
        assert!(Instant::now() < end, "no samples: {:?}", a.status);
        a.apply(Action::Tick);
        std::thread::sleep(Duration::from_millis(10));
    }
    let cancelled_at = Instant::now();
    a.apply(Action::Cancel);
    assert!(!a.busy());
    assert_eq!(a.status.text, "simulation cancelled");
    // The worker ends (its last message after the cancel, then silence) within a chunk.
    let end = cancelled_at + Duration::from_secs(3);
    loop {
        let last = *wakes.lock().unwrap().last().unwrap();
        if last > cancelled_at && last.elapsed() > Duration::from_millis(500) {
            break;
        }
        assert!(Instant::now() < end, "the cancelled live run keeps running");
        std::thread::sleep(Duration::from_millis(20));
    }
}
