//! The app driven headlessly by `Action`s, as a front end would, from the default scenario
//! to an exported report; then the saved session is checked field by field.
//!
//! Every step runs for real: the experiment, the identification, the live simulation and
//! the exports as background jobs.
#![allow(clippy::unwrap_used)]

mod common;

use common::{select, type_into};

use std::path::{Path, PathBuf};
use std::time::Duration;

use softpid::app::{Action, App, Dialog, FieldId, JobKind, Step};
use softpid::ident::Model;
use softpid::session::Session;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn app_in(dir: &Path) -> App {
    App::with_assets(root().join("assets/fingers"), dir.join("sessions"))
}

fn model() -> Model {
    common::closedloop_model("armax2")
}

/// Run the experiment (of `duration` s after the warm-up, or the design's) and the order
/// table of ARMAX orders 1..=`max_order` on one trial, waiting for both jobs.
fn experiment_and_identify(a: &mut App, duration: Option<&str>, max_order: &str) {
    a.apply(Action::GoTo(Step::Experiment));
    if let Some(d) = duration {
        a.apply(Action::SetField(FieldId::DURATION, d.into()));
    }
    select(a, FieldId::RUN_EXPERIMENT);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    a.apply(Action::GoTo(Step::Identify));
    a.apply(Action::SetField(FieldId::MAX_ORDER, max_order.into()));
    a.apply(Action::SetField(FieldId::TRIALS, "1".into()));
    select(a, FieldId::RUN_IDENTIFY);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
}

#[test]
fn walks_every_step_to_an_exported_report_and_saves_the_session() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    assert_eq!(a.step, Step::Finger);

    // 1 Finger: accept the default finger.
    select(&mut a, FieldId::USE_FINGER);
    a.apply(Action::Activate);
    assert!(a.done[Step::Finger.index()]);
    assert_eq!(a.step, Step::Experiment);

    // 2 Experiment: a shorter design, run in the background.
    a.apply(Action::SetField(FieldId::DURATION, "4".into()));
    select(&mut a, FieldId::RUN_EXPERIMENT);
    a.apply(Action::Activate);
    assert!(a.busy(), "the experiment runs off the UI thread");
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    let d = a.session.experiment.dataset.as_ref().unwrap();
    assert_eq!(d.len(), 650);
    assert_eq!(d.warmup, 250);
    assert!(a.done[Step::Experiment.index()]);
    // The autosave was written after the completed step.
    assert!(a.autosave.path().is_file());

    // 3 Identify: ARMAX orders 1–3, one trial, in the background; the recommended row's
    // model is chosen; then another row is picked by hand.
    a.apply(Action::GoTo(Step::Identify));
    a.apply(Action::SetField(FieldId::MAX_ORDER, "3".into()));
    a.apply(Action::SetField(FieldId::TRIALS, "1".into()));
    select(&mut a, FieldId::RUN_IDENTIFY);
    a.apply(Action::Activate);
    assert!(a.busy());
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    let t = a.session.identification.order_table.as_ref().unwrap();
    assert_eq!(t.rows.len(), 3);
    let rec = t.recommended.as_ref().unwrap().n;
    assert_eq!(a.chosen_order, Some(rec));
    assert!(a.done[Step::Identify.index()]);
    let first_row = a.identify_rows_start();
    assert_eq!(
        a.selected[Step::Identify.index()],
        first_row + rec - 1,
        "recommended row selected"
    );
    a.apply(Action::Select(first_row + 1));
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    assert_eq!(a.chosen_order, Some(2));
    assert_eq!(a.session.identification.settings.order, Some(2));
    assert_eq!(a.session.identification.model.as_ref().unwrap().na(), 2);

    // 4 Validate: the report on fresh data, then accept.
    a.apply(Action::GoTo(Step::Validate));
    let v = a.validate_view.as_ref().unwrap();
    assert!(v.fresh);
    assert!(v.report.as_ref().unwrap().scores.fit.unwrap() > 30.0);
    select(&mut a, FieldId::ACCEPT_MODEL);
    a.apply(Action::Activate);
    assert!(a.done[Step::Validate.index()]);
    assert_eq!(a.step, Step::Tune);

    // 5 Tune: Ziegler–Nichols on the ultimate point, then a gain change, then accept.
    a.apply(Action::GoTo(Step::Tune));
    select(&mut a, FieldId::RULE);
    a.apply(Action::Activate);
    let v = a.tune_view.as_ref().unwrap();
    let u = v.ultimate.unwrap();
    assert!((a.tune.cfg.kp - 0.6 * u.ku).abs() < 1e-9 * u.ku);
    assert!(v.analysis.as_ref().unwrap().stable);
    select(&mut a, FieldId::KP);
    let kp0 = a.tune.cfg.kp;
    a.apply(Action::Adjust {
        dir: -1,
        coarse: true,
    });
    assert!((a.tune.cfg.kp - 0.9 * kp0).abs() < 1e-9 * kp0);
    assert_eq!(a.tune.method.to_string(), "manual");
    // The status line follows the hand edit (the rule's gains no longer stand there).
    assert!(
        a.status
            .text
            .starts_with(&format!("manual: kp {:.4}", a.tune.cfg.kp)),
        "{}",
        a.status.text
    );
    select(&mut a, FieldId::ACCEPT_CONTROLLER);
    a.apply(Action::Activate);
    assert!(a.done[Step::Tune.index()]);
    assert_eq!(a.step, Step::Verify, "accepting goes on to Verify");

    // 7 Simulate (the walk's controller is the Tune one: Verify is tested below): live at
    // 1×, paused (no samples arrive), resumed at max speed.
    a.apply(Action::GoTo(Step::Simulate));
    select(&mut a, FieldId::SIM_RUN);
    let started = std::time::Instant::now();
    a.apply(Action::Activate);
    // The baseline runs first; on a loaded machine the first samples may take a while.
    while a.sim.samples.is_empty() && started.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
        a.apply(Action::Tick);
    }
    std::thread::sleep(Duration::from_millis(100));
    a.apply(Action::Tick);
    assert!(a.busy());
    a.apply(Action::Pause);
    std::thread::sleep(Duration::from_millis(100));
    a.apply(Action::Tick);
    let n_paused = a.sim.samples.len();
    // 1× is real time: no more samples than ts = 10 ms allows since the start (plus a
    // frame of 4 in flight), whatever the load.
    let allowed = (started.elapsed().as_secs_f64() / 0.01) as usize + 4;
    assert!(
        n_paused > 0 && n_paused <= allowed,
        "1× is real time: {n_paused} samples, at most {allowed}"
    );
    std::thread::sleep(Duration::from_millis(200));
    a.apply(Action::Tick);
    assert_eq!(a.sim.samples.len(), n_paused, "paused");
    a.apply(Action::CycleSpeed);
    a.apply(Action::CycleSpeed);
    assert_eq!(a.sim.speed, softpid::app::Speed::Max);
    a.apply(Action::Pause);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    assert_eq!(a.sim.samples.len(), a.sim.total);
    let m = a.sim.metrics.as_ref().unwrap();
    assert!(m.stable, "{:?}", a.status);
    assert!(a.sim.baseline.is_some(), "{:?}", a.sim.baseline_error);
    assert!(
        !a.sim.chain.is_empty(),
        "the finger is drawn where the run left it"
    );
    assert!(a.done[Step::Simulate.index()]);
    a.apply(Action::ToggleBaseline);
    assert!(a.sim.baseline_on);
    let r = a.session.simulation.result.as_ref().unwrap();
    assert_eq!(
        r.controller.trace.samples, a.sim.samples,
        "the live run is the stored one"
    );
    assert!(r.baseline.is_some());
    // The robustness sweep, in the background, into the session too.
    select(&mut a, FieldId::SIM_SWEEP);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(300)));
    assert!(!a.sim.sweep.is_empty());
    assert_eq!(
        a.session
            .simulation
            .result
            .as_ref()
            .unwrap()
            .robustness
            .len(),
        a.sim.sweep.len()
    );

    // 8 Report: save as, export the report and the C controller.
    a.apply(Action::GoTo(Step::Report));
    let file = tmp.path().join("sessions/walk.json");
    select(&mut a, FieldId::SAVE_AS);
    a.apply(Action::Activate);
    type_into(&mut a, file.to_str().unwrap());
    assert!(a.wait_for_jobs(Duration::from_secs(30)));
    assert!(!a.dirty, "saved: {:?}", a.status);
    assert_eq!(a.session_path.as_deref(), Some(file.as_path()));
    let out = tmp.path().join("report");
    select(&mut a, FieldId::EXPORT_REPORT);
    a.apply(Action::Activate);
    type_into(&mut a, out.to_str().unwrap());
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    assert!(out.join("report.html").is_file(), "{:?}", a.status);
    assert!(out.join("report.md").is_file());
    let c_file = tmp.path().join("pid.c");
    select(&mut a, FieldId::EXPORT_C);
    a.apply(Action::Activate);
    type_into(&mut a, c_file.to_str().unwrap());
    assert!(a.wait_for_jobs(Duration::from_secs(30)));
    assert!(std::fs::read_to_string(&c_file).unwrap().contains("kp"));
    assert!(a.done[Step::Report.index()]);

    // The saved session holds what the steps produced.
    let (s, warnings) = Session::load(&file).unwrap();
    assert!(warnings.is_empty());
    assert_eq!(
        s.experiment.dataset.as_ref().unwrap().y,
        a.session.experiment.dataset.as_ref().unwrap().y
    );
    assert_eq!(s.identification.model, a.session.identification.model);
    assert_eq!(
        s.identification.order_table,
        a.session.identification.order_table
    );
    let r = s.controller.result.clone().unwrap();
    assert_eq!(r.pid.kp, a.tune.cfg.kp);
    assert_eq!(r.pid.ki, a.tune.cfg.ki);
    assert!(r.pid.extra_integrator);
    assert!(r.stable);
    assert_eq!(r.loop_type, 2);
    assert_eq!(s.simulation.result, a.session.simulation.result);
    // What the app computed step by step is what the session pipeline reproduces.
    softpid::session::pipeline::check_reproducible(&s).unwrap();

    // Reopening it restores the working state.
    let mut b = app_in(tmp.path());
    b.apply(Action::GoTo(Step::Report));
    select(&mut b, FieldId::OPEN);
    b.apply(Action::Activate);
    type_into(&mut b, file.to_str().unwrap());
    assert_eq!(b.tune.cfg.kp, a.tune.cfg.kp);
    assert!(b.done[Step::Tune.index()]);
    assert!(b.done[Step::Simulate.index()]);
    assert_eq!(b.sim.samples.len(), a.sim.samples.len());
    assert_eq!(b.sim.sweep.len(), a.sim.sweep.len());
    assert!(!b.dirty);
}

#[test]
fn bad_typed_values_are_rejected_with_a_message_and_never_applied() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.apply(Action::GoTo(Step::Experiment));
    let hold = a.session.experiment.design.hold;
    select(&mut a, FieldId::HOLD);
    a.apply(Action::Activate); // Enter on a number opens the prompt
    type_into(&mut a, "abc");
    assert_eq!(a.session.experiment.design.hold, hold);
    assert!(a.status.text.contains("not a number"), "{}", a.status.text);
    a.apply(Action::SetField(FieldId::HOLD, "0.015".into()));
    assert_eq!(a.session.experiment.design.hold, hold);
    assert!(a.status.text.contains("multiple"), "{}", a.status.text);
    a.apply(Action::SetField(FieldId::LINKS, "-3".into()));
    assert_eq!(a.session.finger.definition.links.count, 10);
    a.apply(Action::SetField(FieldId::MASS, "-1".into()));
    assert!(a.session.finger.definition.links.mass > 0.0);
    a.apply(Action::SetField(FieldId::LOW, "inf".into()));
    assert_eq!(a.session.experiment.design.low, 25.0);

    // A forward derivative without the extra integrator is improper: rejected.
    a.apply(Action::UseModel(Box::new(model())));
    a.apply(Action::SetField(FieldId::EXTRA_INTEGRATOR, "off".into()));
    a.apply(Action::SetField(FieldId::DERIVATIVE_FORM, "forward".into()));
    assert!(a.status.text.contains("improper"), "{}", a.status.text);
    assert_ne!(a.tune.cfg.derivative, softpid::control::Derivative::Forward);
}

#[test]
fn quitting_with_unsaved_changes_asks_first() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.apply(Action::Quit);
    assert!(a.should_quit, "nothing to save: quits at once");

    let mut a = app_in(tmp.path());
    a.apply(Action::SetField(FieldId::STIFFNESS, "150".into()));
    assert!(a.dirty);
    a.apply(Action::Quit);
    assert_eq!(a.dialog, Some(Dialog::ConfirmQuit));
    a.apply(Action::Confirm(false));
    assert!(!a.should_quit);
    a.apply(Action::Quit);
    a.apply(Action::Confirm(true));
    assert!(a.should_quit);
}

#[test]
fn an_autosave_from_a_crashed_run_is_offered_and_recovered() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.apply(Action::SetField(FieldId::STIFFNESS, "150".into()));
    let p = a.write_recovery().unwrap();
    assert!(p.is_file());

    let mut b = app_in(tmp.path());
    b.check_recovery();
    assert_eq!(b.dialog, Some(Dialog::Recover(p)));
    b.apply(Action::Confirm(true));
    assert_eq!(
        b.session.finger.definition.joints.stiffness,
        softpid::plant::PerJoint::All(150.0)
    );
    assert!(b.dirty, "recovered work is not saved yet");
}

#[test]
fn prompts_take_keys_first() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    select(&mut a, FieldId::GRAVITY);
    a.apply(Action::Edit);
    a.apply(Action::Input('9'));
    a.apply(Action::Cancel);
    assert!(a.prompt.is_none());
    assert_eq!(a.session.finger.definition.environment.gravity, 196.2);
}

#[test]
fn the_optimiser_runs_in_the_background_and_reports_its_trade_off() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.apply(Action::UseModel(Box::new(model())));
    a.apply(Action::GoTo(Step::Tune));
    // Tune opens on the rule's design as soon as a model exists (never on zero gains).
    assert_eq!(a.tune.method.to_string(), "zn");
    assert!(a.tune.cfg.kp > 0.0 && a.tune.cfg.ki > 0.0 && a.tune.cfg.kd > 0.0);
    select(&mut a, FieldId::RULE);
    a.apply(Action::Activate);
    let zn_rmse = a.tune_view.as_ref().unwrap().ramp_rmse.unwrap();
    let ms = a
        .tune_view
        .as_ref()
        .unwrap()
        .analysis
        .as_ref()
        .unwrap()
        .margins
        .ms
        .unwrap();
    a.apply(Action::SetField(FieldId::MS_MAX, format!("{ms}")));
    select(&mut a, FieldId::OPTIMISE);
    a.apply(Action::Activate);
    assert!(a.busy());
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    assert_eq!(a.tune.method.to_string(), "optimise", "{:?}", a.status);
    let v = a.tune_view.as_ref().unwrap();
    assert!(v.ramp_rmse.unwrap() <= zn_rmse * (1.0 + 1e-9));
    assert!(v.analysis.as_ref().unwrap().margins.ms.unwrap() <= ms * (1.0 + 1e-6));
    assert_eq!(a.tradeoff.len(), 5);
    assert!(matches!(
        a.session.controller.settings.method,
        softpid::session::TuningMethod::Optimise { .. }
    ));
}

#[test]
fn the_autosave_after_a_step_takes_milliseconds() {
    // It runs inline on the UI thread (docs/architecture.md §8: jobs over ~50 ms go to a worker); this keeps
    // it honest on a session with a dataset and an order table.
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    experiment_and_identify(&mut a, None, "2");
    let mut s = a.session.clone();
    s.notes = "changed".into();
    let t = std::time::Instant::now();
    let mut auto = softpid::session::Autosave::new(tmp.path().join("sessions/.timing.json"));
    assert!(auto.after_step(&s).unwrap());
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let size = std::fs::metadata(tmp.path().join("sessions/.timing.json"))
        .unwrap()
        .len();
    println!("autosave of {size} bytes: {ms:.1} ms");
    assert!(ms < 50.0, "autosave took {ms:.1} ms");
}

/// The controller as the Tune step holds it, the session's settings and its result, in one
/// tuple: what every controller-structure edit must change (or leave) together.
fn controller_everywhere(
    a: &App,
) -> (
    softpid::control::PidConfig,
    softpid::session::ControllerSettings,
    Option<softpid::control::PidConfig>,
) {
    (
        a.tune.cfg.clone(),
        a.session.controller.settings.clone(),
        a.session.controller.result.as_ref().map(|r| r.pid.clone()),
    )
}

#[test]
fn dead_band_limits_anti_windup_and_filter_n_set_by_field_reach_tune_and_session_and_bad_values_change_nothing()
 {
    use softpid::control::{AntiWindup, Derivative};
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.autosave_enabled = false;
    a.apply(Action::UseModel(Box::new(model())));
    a.apply(Action::GoTo(Step::Tune));
    select(&mut a, FieldId::RULE);
    a.apply(Action::Activate);
    assert_eq!(a.tune.method.to_string(), "zn");
    let set = |a: &mut App, id: FieldId, text: &str| {
        a.apply(Action::SetField(id, text.into()));
        assert_ne!(
            a.status.level,
            softpid::app::Level::Error,
            "{id:?} = {text}: {}",
            a.status.text
        );
    };

    set(&mut a, FieldId::DEAD_BAND, "0.002");
    set(&mut a, FieldId::OUTPUT_LIMITS, "on");
    // Turned on, the limits start at the finger's input range (0–40 actuation units).
    let range = a
        .session
        .finger
        .definition
        .input_range()
        .unwrap_or((0.0, 40.0));
    assert_eq!(a.tune.cfg.limits, Some(range));
    set(&mut a, FieldId::U_MIN, "5");
    set(&mut a, FieldId::U_MAX, "35.5");
    set(&mut a, FieldId::ANTI_WINDUP_MODE, "back-calculation");
    set(&mut a, FieldId::TRACKING_TIME, "0.05");
    set(&mut a, FieldId::DERIVATIVE_FORM, "filtered");
    set(&mut a, FieldId::FILTER_N, "250");

    let want_db = 0.002;
    let want_limits = Some((5.0, 35.5));
    let want_aw = AntiWindup::BackCalculation { tt: 0.05 };
    let want_d = Derivative::Filtered { n: 250.0 };
    let (cfg, settings, pid) = controller_everywhere(&a);
    let pid = pid.expect("the analysed controller is stored in the session");
    for c in [&cfg, &pid] {
        assert_eq!(c.dead_band, want_db);
        assert_eq!(c.limits, want_limits);
        assert_eq!(c.anti_windup, want_aw);
        assert_eq!(c.derivative, want_d);
    }
    assert_eq!(settings.dead_band, want_db);
    assert_eq!(settings.limits, want_limits);
    assert_eq!(settings.anti_windup, want_aw);
    assert_eq!(settings.derivative, want_d);
    // Not gain edits: the gains are still the rule's.
    assert_eq!(a.tune.method.to_string(), "zn");
    // The screen shows what was set.
    let shown = |a: &App, id: FieldId| {
        a.fields(Step::Tune)
            .into_iter()
            .find(|f| f.id == id)
            .unwrap()
            .value
    };
    assert_eq!(shown(&a, FieldId::DEAD_BAND), "0.0020");
    assert_eq!(shown(&a, FieldId::U_MAX), "35.50");
    assert_eq!(shown(&a, FieldId::ANTI_WINDUP_MODE), "back-calculation");
    assert_eq!(shown(&a, FieldId::TRACKING_TIME), "0.0500");
    assert_eq!(shown(&a, FieldId::FILTER_N), "250.00");

    // Invalid values: rejected with a message naming the field as shown, nothing changes.
    let before = controller_everywhere(&a);
    for (id, text, label) in [
        (FieldId::DEAD_BAND, "-0.001", "dead-band (cm)"),
        (FieldId::DEAD_BAND, "abc", "dead-band (cm)"),
        (FieldId::U_MIN, "35.5", "u min"),
        (FieldId::U_MIN, "40", "u min"),
        (FieldId::U_MAX, "5", "u max"),
        (FieldId::U_MAX, "inf", "u max"),
        (FieldId::TRACKING_TIME, "0", "tracking time Tt (s)"),
        (FieldId::TRACKING_TIME, "-1", "tracking time Tt (s)"),
        (FieldId::FILTER_N, "0", "filter N (rad/s)"),
        (FieldId::FILTER_N, "-10", "filter N (rad/s)"),
        (FieldId::ANTI_WINDUP_MODE, "sometimes", "anti-windup"),
        (FieldId::OUTPUT_LIMITS, "maybe", "output limits"),
    ] {
        a.say(softpid::app::Level::Info, "");
        a.apply(Action::SetField(id, text.into()));
        assert_eq!(
            a.status.level,
            softpid::app::Level::Error,
            "{id:?} = {text}"
        );
        assert!(
            a.status.text.starts_with(&format!("{label}: ")),
            "{id:?} = {text}: {}",
            a.status.text
        );
        assert_eq!(
            controller_everywhere(&a),
            before,
            "{id:?} = {text} was applied"
        );
    }
    // The typed-number prompt takes the same text.
    select(&mut a, FieldId::DEAD_BAND);
    a.apply(Action::Activate);
    type_into(&mut a, "-1");
    assert!(a.status.text.contains("≥ 0"), "{}", a.status.text);
    assert_eq!(controller_everywhere(&a), before);
    select(&mut a, FieldId::DEAD_BAND);
    a.apply(Action::Activate);
    type_into(&mut a, "1e-3");
    assert_eq!(a.tune.cfg.dead_band, 0.001);
    assert_eq!(a.session.controller.settings.dead_band, 0.001);

    // Fields that do not apply show "—" and refuse edits: N without the filtered
    // derivative, u min/u max without limits, Tt without back-calculation.
    set(&mut a, FieldId::DERIVATIVE_FORM, "forward");
    set(&mut a, FieldId::OUTPUT_LIMITS, "off");
    set(&mut a, FieldId::ANTI_WINDUP_MODE, "clamping");
    assert_eq!(a.session.controller.settings.limits, None);
    assert_eq!(
        a.session.controller.settings.anti_windup,
        AntiWindup::Clamping
    );
    let before = controller_everywhere(&a);
    for (id, label) in [
        (FieldId::FILTER_N, "filter N (rad/s)"),
        (FieldId::U_MIN, "u min"),
        (FieldId::U_MAX, "u max"),
        (FieldId::TRACKING_TIME, "tracking time Tt (s)"),
    ] {
        assert_eq!(shown(&a, id), "—");
        a.apply(Action::SetField(id, "1".into()));
        assert_eq!(a.status.level, softpid::app::Level::Error);
        assert!(
            a.status.text.starts_with(&format!("{label}: ")),
            "{}",
            a.status.text
        );
        select(&mut a, id);
        a.apply(Action::Activate);
        assert!(
            a.prompt.is_none(),
            "{id:?}: no prompt for a field that does not apply"
        );
        a.apply(Action::Adjust {
            dir: 1,
            coarse: false,
        });
        assert_eq!(controller_everywhere(&a), before);
    }
}

#[test]
fn the_new_tune_fields_step_with_the_arrow_keys_and_cycle_their_choices() {
    use softpid::control::{AntiWindup, Derivative};
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.autosave_enabled = false;
    a.apply(Action::UseModel(Box::new(model())));
    a.apply(Action::GoTo(Step::Tune));
    select(&mut a, FieldId::RULE);
    a.apply(Action::Activate);
    let step = |a: &mut App, id: FieldId, dir: i32, coarse: bool| {
        select(a, id);
        a.apply(Action::Adjust { dir, coarse });
    };
    // Dead-band: 0.0005 cm fine, 0.005 cm coarse, never below 0.
    step(&mut a, FieldId::DEAD_BAND, 1, false);
    assert_eq!(a.tune.cfg.dead_band, 0.0005);
    step(&mut a, FieldId::DEAD_BAND, 1, true);
    assert_eq!(a.tune.cfg.dead_band, 0.0055);
    step(&mut a, FieldId::DEAD_BAND, -1, true);
    step(&mut a, FieldId::DEAD_BAND, -1, true);
    assert_eq!(a.tune.cfg.dead_band, 0.0);
    // The limits open on the finger's input range 0–40 with back-calculation (Tt from the
    // gains); Enter turns them off (on purpose) and on again; the bounds step by 0.5.
    select(&mut a, FieldId::OUTPUT_LIMITS);
    assert_eq!(a.tune.cfg.limits, Some((0.0, 40.0)));
    assert!(matches!(
        a.tune.cfg.anti_windup,
        AntiWindup::BackCalculation { .. }
    ));
    a.apply(Action::Activate);
    assert_eq!(a.tune.cfg.limits, None);
    a.apply(Action::Activate);
    let (lo, hi) = a.tune.cfg.limits.unwrap();
    assert_eq!((lo, hi), (0.0, 40.0));
    step(&mut a, FieldId::U_MAX, -1, false);
    assert_eq!(a.tune.cfg.limits, Some((lo, hi - 0.5)));
    // Anti-windup cycles back-calculation → none → clamping → back-calculation (with a
    // positive Tt) → none.
    step(&mut a, FieldId::ANTI_WINDUP_MODE, 1, false);
    assert_eq!(a.tune.cfg.anti_windup, AntiWindup::None);
    step(&mut a, FieldId::ANTI_WINDUP_MODE, 1, false);
    assert_eq!(a.tune.cfg.anti_windup, AntiWindup::Clamping);
    step(&mut a, FieldId::ANTI_WINDUP_MODE, 1, false);
    let AntiWindup::BackCalculation { tt } = a.tune.cfg.anti_windup else {
        panic!("{:?}", a.tune.cfg.anti_windup)
    };
    assert!(tt >= a.tune.cfg.ts, "{tt}");
    step(&mut a, FieldId::TRACKING_TIME, 1, true);
    let AntiWindup::BackCalculation { tt: tt2 } = a.tune.cfg.anti_windup else {
        panic!("{:?}", a.tune.cfg.anti_windup)
    };
    assert!((tt2 - 1.1 * tt).abs() < 1e-12, "{tt} → {tt2}");
    step(&mut a, FieldId::ANTI_WINDUP_MODE, 1, false);
    assert_eq!(a.tune.cfg.anti_windup, AntiWindup::None);
    // The filtered derivative starts at N = 100 rad/s; N steps by 1 % / 10 % and is kept
    // when "filtered" is chosen again.
    a.apply(Action::SetField(
        FieldId::DERIVATIVE_FORM,
        "filtered".into(),
    ));
    assert_eq!(a.tune.cfg.derivative, Derivative::Filtered { n: 100.0 });
    step(&mut a, FieldId::FILTER_N, 1, true);
    let Derivative::Filtered { n } = a.tune.cfg.derivative else {
        panic!()
    };
    assert!((n - 110.0).abs() < 1e-9, "{n}");
    a.apply(Action::SetField(
        FieldId::DERIVATIVE_FORM,
        "filtered".into(),
    ));
    assert_eq!(a.tune.cfg.derivative, Derivative::Filtered { n });
    // The analysis follows N like a gain: C(z) changed, so did the stored result.
    assert_eq!(
        a.session.controller.result.as_ref().unwrap().pid.derivative,
        Derivative::Filtered { n }
    );
}

/// The default scenario with a short experiment (4 s), ARMAX orders 1–3 on one trial and the
/// Ziegler–Nichols design the Tune step opens on: what the Verify step needs, made once.
fn identified_session() -> Session {
    static S: std::sync::OnceLock<Session> = std::sync::OnceLock::new();
    S.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let mut a = app_in(tmp.path());
        a.autosave_enabled = false;
        experiment_and_identify(&mut a, Some("4"), "3");
        assert!(a.session.identification.model.is_some(), "{:?}", a.status);
        let r = a.session.controller.result.as_ref().unwrap();
        assert!(r.stable, "the ZN design Tune opens on is stable");
        a.session.clone()
    })
    .clone()
}

/// The app on [`identified_session`] at the Verify step (no autosave).
fn verify_app(dir: &Path) -> App {
    let mut a = App::with_session(
        identified_session(),
        None,
        root().join("assets/fingers"),
        dir.join("sessions"),
    );
    a.autosave_enabled = false;
    a.apply(Action::GoTo(Step::Verify));
    a
}

#[test]
fn the_tune_on_plant_toggle_is_the_session_setting_and_makes_verify_due_again() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = verify_app(tmp.path());
    assert!(!a.session.simulation.settings.tune_on_plant);
    a.done[Step::Verify.index()] = true;
    select(&mut a, FieldId::TUNE_ON_PLANT);
    a.apply(Action::Activate);
    assert!(a.session.simulation.settings.tune_on_plant);
    assert!(
        !a.done[Step::Verify.index()],
        "a table made without it no longer answers the setting"
    );
    // Saved and reopened, the setting is the session's (what `softpid run --tune-on-plant` sets).
    let path = tmp.path().join("tuned.json");
    softpid::session::store::save(&a.session, &path).unwrap();
    let (back, _) = softpid::session::store::load(&path).unwrap();
    assert!(back.simulation.settings.tune_on_plant);
    a.apply(Action::Activate);
    assert!(!a.session.simulation.settings.tune_on_plant);
}

/// Enter on [Run verification on the finger].
fn start_verification(a: &mut App) {
    select(a, FieldId::RUN_VERIFICATION);
    a.apply(Action::Activate);
}

#[test]
fn the_verification_runs_in_the_background_and_the_adopted_row_becomes_the_controller_everywhere() {
    use softpid::session::AdoptionKind;
    use softpid::sim::candidates::USER_CANDIDATE;
    let tmp = tempfile::tempdir().unwrap();
    let mut a = verify_app(tmp.path());
    assert_eq!(Step::ALL.len(), 8);
    assert_eq!(Step::Verify.index(), 5);
    assert_eq!(Step::Verify.title(), "Verify");
    let labels: Vec<&str> = a.fields(Step::Verify).iter().map(|f| f.label).collect();
    assert_eq!(
        labels,
        [
            "[ Run verification on the finger ]",
            "[ Adopt recommended ]",
            "tune on the plant (≈10 s more)",
            "[ Qualify on the external plant ]",
            "[ … and on every plant case ]"
        ]
    );
    assert!(!a.done[Step::Verify.index()]);
    let tune_pid = a.session.controller.result.as_ref().unwrap().pid.clone();

    start_verification(&mut a);
    assert!(a.job(softpid::app::JobKind::Verify).is_some(), "a job");
    assert!(a.wait_for_jobs(Duration::from_secs(300)), "{:?}", a.status);
    let v = a.session.verification.result.clone().expect("the table");
    assert!(v.candidates.len() > 10, "{} candidates", v.candidates.len());
    // The Tune controller is the last row, judged by the same rules.
    let user = v.candidates.last().unwrap();
    assert_eq!(user.candidate.name, USER_CANDIDATE);
    assert_eq!(user.candidate.config, tune_pid);
    assert!(a.session.verification.adopted.is_none());
    assert!(!a.done[Step::Verify.index()], "not done before adopting");
    assert_eq!(a.list_len(Step::Verify), 5 + v.candidates.len());
    let rec = v.recommended.expect("a candidate qualifies on the finger");
    let c = v.candidates[rec].clone();
    assert!(c.qualifies());
    // The recommended row is selected and named in the status line.
    assert_eq!(a.selected_candidate(), Some(rec));
    assert_eq!(
        a.selected[Step::Verify.index()],
        a.verify_rows_start() + rec
    );
    assert!(
        a.status
            .text
            .contains(&format!("recommended {}", c.candidate.name)),
        "{}",
        a.status.text
    );

    // [Adopt recommended]: the candidate's configuration is the session's controller and
    // the Tune working copy, as manual gains.
    select(&mut a, FieldId::ADOPT_RECOMMENDED);
    a.apply(Action::Activate);
    let ad = a.session.verification.adopted.clone().unwrap();
    assert_eq!(ad.kind, AdoptionKind::Recommended);
    assert_eq!(ad.candidate, Some(rec));
    assert!(ad.verified);
    assert_eq!(
        a.session.controller.result.as_ref().unwrap().pid,
        c.candidate.config
    );
    assert_eq!(a.tune.cfg, c.candidate.config);
    assert_eq!(a.tune.method.to_string(), "manual");
    assert!(matches!(
        a.session.controller.settings.method,
        softpid::session::TuningMethod::Manual { .. }
    ));
    assert_eq!(
        a.status.text,
        format!("adopted {}: qualifies", c.candidate.name)
    );
    assert!(a.done[Step::Verify.index()]);
    assert!(!a.done[Step::Simulate.index()]);
    assert!(!a.done[Step::Report.index()]);
    // Tune shows it: its fields carry the adopted gains and dead-band.
    let shown = |a: &App, id: FieldId| {
        a.fields(Step::Tune)
            .into_iter()
            .find(|f| f.id == id)
            .unwrap()
            .raw
    };
    assert_eq!(shown(&a, FieldId::KP), format!("{}", c.candidate.config.kp));
    assert_eq!(
        shown(&a, FieldId::DEAD_BAND),
        format!("{}", c.candidate.config.dead_band)
    );
    assert!(a.tune_adoption_note().unwrap().contains(&c.candidate.name));
    // What the app adopted is what the session pipeline reproduces (table, adoption,
    // controller settings and result).
    softpid::session::pipeline::check_reproducible(&a.session).unwrap();

    // Simulate runs the adopted controller: the live run is the verification's run.
    a.apply(Action::GoTo(Step::Simulate));
    a.apply(Action::CycleSpeed);
    a.apply(Action::CycleSpeed);
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(180)));
    let m = a.sim.metrics.as_ref().unwrap();
    assert!(
        (m.after_first_flip.rmse - c.metrics.after_first_flip.rmse).abs() < 1e-9,
        "live {} vs verified {}",
        m.after_first_flip.rmse,
        c.metrics.after_first_flip.rmse
    );
    assert!(a.done[Step::Verify.index()], "simulating keeps Verify done");

    // Enter on another row adopts the user's choice, whatever its verdict.
    a.apply(Action::GoTo(Step::Verify));
    let other = (0..v.candidates.len()).find(|i| *i != rec).unwrap();
    a.apply(Action::Select(a.verify_rows_start() + other));
    a.apply(Action::Activate);
    let ad = a.session.verification.adopted.clone().unwrap();
    assert_eq!(ad.kind, AdoptionKind::ChosenByUser);
    assert_eq!(ad.candidate, Some(other));
    assert_eq!(a.tune.cfg, v.candidates[other].candidate.config);
    assert_eq!(
        a.session.controller.result.as_ref().unwrap().pid,
        v.candidates[other].candidate.config
    );
    assert!(!a.done[Step::Simulate.index()], "the controller changed");
    assert!(
        a.adoption_line()
            .contains(&v.candidates[other].candidate.name)
    );

    // A saved and reopened session restores the step as done, on the adopted row.
    let file = tmp.path().join("verified.json");
    a.session.save(&file).unwrap();
    let (s, _) = Session::load(&file).unwrap();
    let b = App::with_session(
        s,
        Some(file),
        root().join("assets/fingers"),
        tmp.path().join("sessions"),
    );
    assert!(b.done[Step::Verify.index()]);
    assert_eq!(b.tune.cfg, v.candidates[other].candidate.config);
    assert_eq!(b.selected_candidate(), Some(other));
    assert_eq!(
        b.session.verification.adopted,
        a.session.verification.adopted
    );

    // Changing the controller in Tune ends the adoption: Verify is stale again.
    a.apply(Action::GoTo(Step::Tune));
    a.apply(Action::SetField(
        FieldId::KP,
        format!("{}", 0.9 * a.tune.cfg.kp),
    ));
    assert!(a.session.verification.adopted.is_none());
    assert!(!a.done[Step::Verify.index()]);
    assert!(
        a.session.verification.result.is_some(),
        "the table stays to adopt from again"
    );
    assert!(a.adoption_line().contains("NOT VERIFIED"));
}

#[test]
fn the_verification_shows_its_progress_within_300_ms() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = verify_app(tmp.path());
    start_verification(&mut a);
    let t0 = std::time::Instant::now();
    let j = a.job(softpid::app::JobKind::Verify).expect("a job at once");
    assert!(!j.label.is_empty(), "a label at once");
    loop {
        a.apply(Action::Tick);
        let j = a.job(softpid::app::JobKind::Verify).unwrap();
        if j.label != "starting" {
            assert_eq!(j.label, "designing candidates");
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_millis(300),
            "no progress after {:?}",
            t0.elapsed()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    a.apply(Action::Cancel);
    assert!(!a.busy());
}

#[test]
fn esc_cancels_the_verification_and_keeps_the_previous_table() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = verify_app(tmp.path());
    start_verification(&mut a);
    assert!(a.wait_for_jobs(Duration::from_secs(300)), "{:?}", a.status);
    select(&mut a, FieldId::ADOPT_RECOMMENDED);
    a.apply(Action::Activate);
    let table = a.session.verification.result.clone().unwrap();
    let adopted = a.session.verification.adopted.clone();
    let controller = a.session.controller.clone();
    assert!(a.done[Step::Verify.index()]);

    // Again, cancelled once the candidates run on the finger.
    start_verification(&mut a);
    let end = std::time::Instant::now() + Duration::from_secs(120);
    while a
        .job(softpid::app::JobKind::Verify)
        .is_some_and(|j| !j.label.ends_with("candidates"))
    {
        assert!(std::time::Instant::now() < end, "no candidate progress");
        a.apply(Action::Tick);
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(a.busy(), "still running: {:?}", a.status);
    a.apply(Action::Cancel);
    assert!(!a.busy());
    assert_eq!(a.status.text, "verification cancelled");
    std::thread::sleep(Duration::from_millis(200));
    a.apply(Action::Tick);
    assert_eq!(a.session.verification.result.as_ref(), Some(&table));
    assert_eq!(a.session.verification.adopted, adopted);
    assert_eq!(a.session.controller, controller);
    assert!(a.done[Step::Verify.index()], "the adoption still holds");
}

#[test]
fn the_operating_input_is_one_simulate_field_checked_against_the_finger_range() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.session.finger.definition.actuation.u_min = Some(0.0);
    a.session.finger.definition.actuation.u_max = Some(40.0);
    a.apply(Action::GoTo(Step::Simulate));
    let row = a
        .fields(Step::Simulate)
        .into_iter()
        .find(|f| f.id == FieldId::SIM_U0)
        .unwrap();
    assert_eq!(row.value, "27.50");
    a.apply(Action::SetField(FieldId::SIM_U0, "30".into()));
    assert_eq!(a.session.simulation.settings.u0, 30.0);
    // ←/→ steps the typed value by 0.5 (5 with Shift).
    select(&mut a, FieldId::SIM_U0);
    a.apply(Action::Adjust {
        dir: -1,
        coarse: false,
    });
    assert_eq!(a.session.simulation.settings.u0, 29.5);
    // Outside the finger's input range, or not a number: refused, nothing changed.
    for bad in ["1000", "abc", "nan"] {
        a.apply(Action::SetField(FieldId::SIM_U0, bad.into()));
        assert_eq!(a.session.simulation.settings.u0, 29.5, "{bad}");
        assert!(
            a.status.text.starts_with("operating u₀: "),
            "{bad}: {}",
            a.status.text
        );
    }
}

/// The nominal finger's run of `cfg` as the Tune screen's plant preview makes it, computed here
/// from the core: `FingerSetup::simulate` of the thesis ramp from the rest ΔR and a 10 s hold,
/// no step, on the session's finger setup (finger, integration settings, Simulate's u₀).
fn plant_truth(s: &Session, cfg: &softpid::control::PidConfig) -> softpid::sim::RunMetrics {
    use softpid::sim::{Reference, Scenario};
    let setup = softpid::session::pipeline::finger_setup(s);
    let scenario = Scenario {
        main: Reference::thesis_ramp(setup.rest_delta_r().unwrap()),
        hold: 10.0,
        step: None,
        step_duration: 0.0,
    };
    let pid = softpid::control::Pid::new(cfg.clone()).unwrap();
    setup.simulate(&pid, &scenario).unwrap().metrics
}

#[test]
fn the_tune_step_previews_the_working_controller_on_the_finger_and_the_last_edit_wins() {
    use softpid::app::JobKind;
    use softpid::app::text::plant_preview;
    let tmp = tempfile::tempdir().unwrap();
    let mut a = App::with_session(
        identified_session(),
        None,
        root().join("assets/fingers"),
        tmp.path().join("sessions"),
    );
    a.autosave_enabled = false;
    assert!(
        a.plant_preview.is_none(),
        "nothing runs before Tune is shown"
    );
    a.apply(Action::GoTo(Step::Tune));
    assert!(a.plant_preview.as_ref().unwrap().running, "opening Tune");
    assert!(a.wait_for_jobs(Duration::from_secs(60)));

    // A kp step starts the preview of the new controller at once, off the UI thread.
    select(&mut a, FieldId::KP);
    a.apply(Action::Adjust {
        dir: -1,
        coarse: true,
    });
    let cfg1 = a.tune.cfg.clone();
    let p = a.plant_preview.as_ref().unwrap();
    assert!(p.running && p.config == cfg1 && p.metrics.is_none());
    assert!(a.busy());
    assert!(
        a.jobs.is_empty(),
        "its own slot, not one of the user's jobs"
    );
    assert_eq!(plant_preview(&a).1, "plant: simulating…");
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    let p = a.plant_preview.as_ref().unwrap();
    assert!(!p.running && p.error.is_none(), "{p:?}");
    let m1 = p.metrics.clone().unwrap();
    assert_eq!(m1, plant_truth(&a.session, &cfg1), "exactly the core's run");
    let (_, line) = plant_preview(&a);
    assert!(
        line.starts_with(&format!(
            "plant: ramp RMSE {:.5} cm · ",
            m1.after_first_flip.rmse
        )),
        "{line}"
    );
    assert!(
        line.ends_with(if m1.hunting() { "cm" } else { "no hunting" }),
        "{line}"
    );

    // Two quick edits: the first run finishes unread and is superseded; only the last shows.
    let kp1 = cfg1.kp;
    a.apply(Action::SetField(FieldId::KP, format!("{}", 0.8 * kp1)));
    let cfg2 = a.tune.cfg.clone();
    std::thread::sleep(Duration::from_millis(300));
    a.apply(Action::SetField(FieldId::KP, format!("{}", 0.7 * kp1)));
    let cfg3 = a.tune.cfg.clone();
    assert_ne!(cfg2, cfg3);
    assert_eq!(a.plant_preview.as_ref().unwrap().config, cfg3);
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    let p = a.plant_preview.as_ref().unwrap();
    assert_eq!(p.config, cfg3);
    let m3 = p.metrics.clone().unwrap();
    assert_eq!(m3, plant_truth(&a.session, &cfg3));
    assert_ne!(m3, plant_truth(&a.session, &cfg2), "not the first edit's");

    // A result that no longer fits (u₀ changed while it ran) is dropped and shown stale;
    // back on Tune the preview runs again on the new u₀.
    a.apply(Action::SetField(FieldId::KP, format!("{}", 0.75 * kp1)));
    let cfg4 = a.tune.cfg.clone();
    a.apply(Action::GoTo(Step::Simulate));
    a.apply(Action::SetField(FieldId::SIM_U0, "28".into()));
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    let p = a.plant_preview.as_ref().unwrap();
    assert!(!p.running && p.metrics.is_none(), "dropped: {p:?}");
    assert!(plant_preview(&a).1.starts_with("plant: stale"));
    a.apply(Action::GoTo(Step::Tune));
    assert!(a.plant_preview.as_ref().unwrap().running);
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    let m4 = a.plant_preview.as_ref().unwrap().metrics.clone().unwrap();
    assert_eq!(m4, plant_truth(&a.session, &cfg4));

    // It neither blocks nor cancels the user's jobs, and Esc cancels theirs, not it.
    a.apply(Action::GoTo(Step::Verify));
    start_verification(&mut a);
    a.apply(Action::GoTo(Step::Tune));
    a.apply(Action::SetField(FieldId::KP, format!("{}", 0.9 * kp1)));
    assert!(a.job(JobKind::Verify).is_some(), "the verification goes on");
    assert!(a.plant_preview.as_ref().unwrap().running);
    a.apply(Action::Cancel);
    assert!(a.job(JobKind::Verify).is_none());
    assert_eq!(a.status.text, "verification cancelled");
    assert!(
        a.plant_preview.as_ref().unwrap().running,
        "Esc leaves the preview"
    );
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    let cfg5 = a.tune.cfg.clone();
    let m5 = a.plant_preview.as_ref().unwrap().metrics.clone().unwrap();
    assert_eq!(m5, plant_truth(&a.session, &cfg5));
}

#[test]
fn finger_refusals_name_the_field_as_the_screen_does_and_say_what_it_takes() {
    use softpid::plant::PerJoint;
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    let refused = |a: &mut App, id: FieldId, text: &str| {
        let before = a.session.finger.definition.clone();
        a.apply(Action::SetField(id, text.into()));
        assert_eq!(a.session.finger.definition, before, "{text} was applied");
        let msg = a.status.text.clone();
        for leak in ["--set", "untagged", "variant", "joints.", "links.", "usize"] {
            assert!(!msg.contains(leak), "`{leak}` in: {msg}");
        }
        msg
    };
    assert_eq!(
        refused(&mut a, FieldId::FRICTION, "abc"),
        "friction: `abc` is not a number; give one value for every joint or a list of 10 values"
    );
    assert_eq!(
        refused(&mut a, FieldId::FRICTION, "0.1, 0.2"),
        "friction: 2 values for 10 joints; give one value for every joint or a list of 10 values"
    );
    assert_eq!(
        refused(&mut a, FieldId::FRICTION, "-1"),
        "friction: expected a number ≥ 0, found -1"
    );
    assert_eq!(
        refused(&mut a, FieldId::LINKS, "500"),
        "links N: expected a whole number in [1, 200], found 500"
    );
    assert_eq!(
        refused(&mut a, FieldId::STIFFNESS, "0"),
        "stiffness k: expected a number > 0, found 0"
    );
    assert_eq!(
        refused(&mut a, FieldId::MASS, "heavy"),
        "link mass: `heavy` is not a number; give a number > 0"
    );
    assert_eq!(
        refused(&mut a, FieldId::GRAVITY, ""),
        "gravity: no value given; give a number ≥ 0"
    );

    // One value per joint is taken as a list; the prompt opens on it, ←/→ scale it.
    let list = "0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1";
    a.apply(Action::SetField(FieldId::FRICTION, format!("[{list}]")));
    assert_eq!(
        a.session.finger.definition.joints.friction,
        PerJoint::Each(vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
    );
    assert_eq!(a.status.text, format!("friction = {list}"));
    let row = a
        .fields(Step::Finger)
        .into_iter()
        .find(|f| f.id == FieldId::FRICTION)
        .unwrap();
    assert_eq!(row.raw, list);
    assert_eq!(
        refused(
            &mut a,
            FieldId::FRICTION,
            "0.1, 0.2, x, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1"
        ),
        "friction: `x` is not a number; give one value for every joint or a list of 10 values"
    );
    assert_eq!(
        refused(
            &mut a,
            FieldId::FRICTION,
            "0.1 0.2 0.3 0.4 0.5 0.6 0.7 0.8 0.9 -1"
        ),
        "friction: expected a number ≥ 0, found -1 at joint 10"
    );
    // A list that would not fit the new number of links: says which and what to do.
    assert_eq!(
        refused(&mut a, FieldId::LINKS, "5"),
        "links N: friction is a list of 10 values, one per joint; give it one value or a list of 5 first"
    );
    select(&mut a, FieldId::FRICTION);
    a.apply(Action::Adjust {
        dir: 1,
        coarse: true,
    });
    let PerJoint::Each(v) = &a.session.finger.definition.joints.friction else {
        panic!("the list became one value");
    };
    assert!((v[9] / v[0] - 10.0).abs() < 1e-9, "{v:?}");
    assert!((v[0] - 0.11).abs() < 1e-9, "{v:?}");
    a.apply(Action::SetField(FieldId::FRICTION, "0.3".into()));
    assert_eq!(
        a.session.finger.definition.joints.friction,
        PerJoint::All(0.3)
    );
    a.apply(Action::SetField(FieldId::LINKS, "5".into()));
    assert_eq!(a.session.finger.definition.links.count, 5);
    assert_eq!(a.status.text, "links N = 5");
    assert_eq!(
        refused(&mut a, FieldId::STIFFNESS, "abc"),
        "stiffness k: `abc` is not a number; give one value for every joint or a list of 5 values"
    );
}

#[test]
fn save_and_quit_writes_the_file_then_quits_and_a_failed_save_does_not_quit() {
    let tmp = tempfile::tempdir().unwrap();
    // No file yet: the Save-as prompt first; the app quits once the file is written.
    let mut a = app_in(tmp.path());
    a.apply(Action::SetField(FieldId::STIFFNESS, "150".into()));
    a.apply(Action::Quit);
    assert_eq!(a.dialog, Some(Dialog::ConfirmQuit));
    a.apply(Action::SaveAndQuit);
    assert!(a.dialog.is_none());
    assert_eq!(
        a.prompt.as_ref().map(|p| &p.target),
        Some(&softpid::app::PromptTarget::SaveAs)
    );
    assert!(!a.should_quit);
    let file = tmp.path().join("sessions/quit.json");
    type_into(&mut a, file.to_str().unwrap());
    assert!(a.wait_for_jobs(Duration::from_secs(30)));
    assert!(a.should_quit, "{:?}", a.status);
    assert!(!a.dirty);
    let (s, _) = Session::load(&file).unwrap();
    assert_eq!(
        s.finger.definition.joints.stiffness,
        softpid::plant::PerJoint::All(150.0)
    );

    // With a file: saved there, then quits.
    let mut b = app_in(tmp.path());
    b.apply(Action::GoTo(Step::Report));
    select(&mut b, FieldId::OPEN);
    b.apply(Action::Activate);
    type_into(&mut b, file.to_str().unwrap());
    b.apply(Action::SetField(FieldId::STIFFNESS, "160".into()));
    b.apply(Action::Quit);
    b.apply(Action::SaveAndQuit);
    assert!(b.prompt.is_none());
    assert!(b.wait_for_jobs(Duration::from_secs(30)));
    assert!(b.should_quit, "{:?}", b.status);
    let (s, _) = Session::load(&file).unwrap();
    assert_eq!(
        s.finger.definition.joints.stiffness,
        softpid::plant::PerJoint::All(160.0)
    );

    // A save that fails does not quit, and says why.
    let mut c = app_in(tmp.path());
    let blocker = tmp.path().join("not-a-folder");
    std::fs::write(&blocker, "x").unwrap();
    c.session_path = Some(blocker.join("s.json"));
    c.apply(Action::SetField(FieldId::STIFFNESS, "170".into()));
    c.apply(Action::Quit);
    c.apply(Action::SaveAndQuit);
    assert!(c.wait_for_jobs(Duration::from_secs(30)));
    assert!(!c.should_quit);
    assert!(c.dirty);
    assert!(
        c.status.text.contains("cannot save") && c.status.text.ends_with("; not quitting"),
        "{}",
        c.status.text
    );
    // Cancelling the Save-as prompt does not quit either.
    let mut d = app_in(tmp.path());
    d.apply(Action::SetField(FieldId::STIFFNESS, "170".into()));
    d.apply(Action::Quit);
    d.apply(Action::SaveAndQuit);
    d.apply(Action::Cancel);
    assert!(d.prompt.is_none());
    assert!(!d.should_quit);
    assert_eq!(d.status.text, "not saved, not quitting");
    // … and a later save does not quit by surprise.
    d.apply(Action::Save);
    type_into(&mut d, tmp.path().join("sessions/d.json").to_str().unwrap());
    assert!(d.wait_for_jobs(Duration::from_secs(30)));
    assert!(!d.should_quit);
}

#[test]
fn a_reopened_session_shows_the_report_done_and_the_optimisers_trade_off() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.apply(Action::UseModel(Box::new(model())));
    a.apply(Action::GoTo(Step::Tune));
    select(&mut a, FieldId::OPTIMISE);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    assert_eq!(a.tradeoff.len(), 5, "{:?}", a.status);
    assert_eq!(a.session.controller.tradeoff.len(), 5);
    // Save, then export the C controller: the session's file records the export.
    a.apply(Action::GoTo(Step::Report));
    let file = tmp.path().join("sessions/reopen.json");
    select(&mut a, FieldId::SAVE_AS);
    a.apply(Action::Activate);
    type_into(&mut a, file.to_str().unwrap());
    assert!(a.wait_for_jobs(Duration::from_secs(30)));
    let c_file = tmp.path().join("pid.c");
    select(&mut a, FieldId::EXPORT_C);
    a.apply(Action::Activate);
    type_into(&mut a, c_file.to_str().unwrap());
    assert!(a.wait_for_jobs(Duration::from_secs(30)));
    assert!(c_file.is_file(), "{:?}", a.status);
    assert!(a.done[Step::Report.index()]);
    assert!(
        !a.dirty,
        "the file was re-saved with the export: nothing to ask at quit"
    );
    let (s, w) = Session::load(&file).unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(s.report.exported, vec![c_file.display().to_string()]);
    assert_eq!(s.controller.tradeoff, a.session.controller.tradeoff);
    assert_eq!(s, a.session, "the file is the session in memory");

    // Reopened: Report ✓, the exported file listed, the trade-off curve back in Tune.
    let mut b = app_in(tmp.path());
    b.apply(Action::GoTo(Step::Report));
    select(&mut b, FieldId::OPEN);
    b.apply(Action::Activate);
    type_into(&mut b, file.to_str().unwrap());
    assert!(b.done[Step::Report.index()], "{:?}", b.status);
    assert_eq!(b.exports, vec![c_file.display().to_string()]);
    assert_eq!(b.tradeoff, a.tradeoff);
    assert!(!b.dirty);
    let screen = {
        let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(100, 30)).unwrap();
        t.draw(|f| f.render_widget(&b, f.area())).unwrap();
        format!("{}", t.backend())
    };
    assert!(screen.contains("8 Report ✓"), "{screen}");
    b.apply(Action::GoTo(Step::Tune));
    let screen = {
        let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(100, 30)).unwrap();
        t.draw(|f| f.render_widget(&b, f.area())).unwrap();
        format!("{}", t.backend())
    };
    assert!(screen.contains("trade-off"), "{screen}");

    // An edit makes the export stale: the ✓ goes, and the record with it.
    b.apply(Action::SetField(
        FieldId::KP,
        format!("{}", 1.1 * b.tune.cfg.kp),
    ));
    assert!(!b.done[Step::Report.index()]);
    assert!(b.session.report.exported.is_empty());

    // A session without the new sections (an older file) opens with neither.
    let (old, w) = Session::load(root().join("sessions/example.json")).unwrap();
    assert!(w.is_empty());
    assert!(old.controller.tradeoff.is_empty() && old.report.exported.is_empty());
    let c = App::with_session(
        old,
        None,
        root().join("assets/fingers"),
        tmp.path().join("sessions"),
    );
    assert!(!c.done[Step::Report.index()]);
    assert!(c.tradeoff.is_empty());
}

#[test]
fn experiment_refusals_name_the_fields_by_their_labels() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = app_in(tmp.path());
    a.apply(Action::GoTo(Step::Experiment));
    let design = a.session.experiment.design.clone();
    let refused = |a: &mut App, id: FieldId, text: &str| {
        a.apply(Action::SetField(id, text.into()));
        assert_eq!(a.session.experiment.design, design, "{text} was applied");
        a.status.text.clone()
    };
    assert_eq!(
        refused(&mut a, FieldId::LOW, "30"),
        "low level: expected a number below the high level 30, found 30"
    );
    assert_eq!(
        refused(&mut a, FieldId::HIGH, "20"),
        "high level: expected a number above the low level 25, found 20"
    );
    assert_eq!(
        refused(&mut a, FieldId::DURATION, "0.015"),
        "duration: 0.015 s is not a whole multiple of the sample time 0.01 s"
    );
    assert_eq!(
        refused(&mut a, FieldId::HOLD, "abc"),
        "hold: `abc` is not a number; give a number > 0"
    );
    a.apply(Action::SetField(FieldId::KIND, "mls".into()));
    assert_eq!(
        refused_mls(&mut a, "40"),
        "register n: 40 must be between 2 and 31"
    );
}

fn refused_mls(a: &mut App, text: &str) -> String {
    let before = a.session.experiment.design.clone();
    a.apply(Action::SetField(FieldId::SEED_OR_REGISTER, text.into()));
    assert_eq!(a.session.experiment.design, before);
    a.status.text.clone()
}

#[test]
fn esc_during_a_restart_keeps_the_last_run_an_edit_marks_it_stale_and_sweep_rows_are_selectable() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = verify_app(tmp.path());
    a.apply(Action::GoTo(Step::Simulate));
    a.apply(Action::CycleSpeed);
    a.apply(Action::CycleSpeed);
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    let first = a.sim.samples.clone();
    let metrics = a.sim.metrics.clone().unwrap();
    assert_eq!(first.len(), a.sim.total, "a complete run");
    assert!(!a.sim_stale());
    assert!(
        a.status
            .text
            .starts_with("simulation finished: ramp RMSE* "),
        "the verdict in words: {}",
        a.status.text
    );

    // Restart, then Esc before it ends: the finished run comes back whole.
    select(&mut a, FieldId::SIM_RESTART);
    a.apply(Action::Activate);
    assert!(a.job(JobKind::Simulate).is_some());
    assert!(
        a.sim.metrics.is_none(),
        "the restart clears the view while it runs"
    );
    a.apply(Action::Cancel);
    assert!(a.job(JobKind::Simulate).is_none());
    assert_eq!(a.sim.samples, first, "Esc keeps the last complete run");
    assert_eq!(a.sim.metrics.as_ref(), Some(&metrics));
    assert_eq!(a.sim.speed, softpid::app::Speed::Max);
    assert!(a.done[Step::Simulate.index()]);

    // Editing the controller: the run stays drawn, marked stale; a new run clears the mark.
    a.apply(Action::GoTo(Step::Tune));
    a.apply(Action::SetField(
        FieldId::KP,
        format!("{}", 1.1 * a.tune.cfg.kp),
    ));
    assert!(!a.done[Step::Simulate.index()]);
    assert!(a.sim_stale(), "a run of the old gains is stale");
    a.apply(Action::GoTo(Step::Simulate));
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    assert!(!a.sim_stale(), "not stale while the new run runs");
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    assert!(!a.sim_stale());
    assert_ne!(a.sim.samples, first, "the new gains' run");

    // The sweep's rows follow the fields: ↓ walks into them, Enter says the row in words.
    select(&mut a, FieldId::SIM_SWEEP);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(300)));
    let n = a.sim.sweep.len();
    assert!(n >= 2, "{:?}", a.status);
    assert_eq!(a.list_len(Step::Simulate), a.sweep_rows_start() + n);
    for _ in 0..a.list_len(Step::Simulate) + 3 {
        a.apply(Action::Down);
    }
    assert_eq!(a.selected_sweep_row(), Some(n - 1), "stops on the last row");
    a.apply(Action::Activate);
    let last = &a.sim.sweep[n - 1].variation.name;
    assert!(
        a.status.text.starts_with(&format!("{last}: ")),
        "{}",
        a.status.text
    );
}

#[test]
fn simulate_refuses_a_ramp_beyond_the_range_and_names_the_operating_point_that_centres_it() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = verify_app(tmp.path());
    a.apply(Action::GoTo(Step::Finger));
    a.apply(Action::SetField(FieldId::STIFFNESS, "260".into()));
    // The Finger step says it before anything runs.
    let short = a.finger_view.short.join(" · ");
    assert!(
        short.contains("range 0–40 (finger)") && short.contains("ramp needs u ≈ 43.1: u₀ 12.3"),
        "{short}"
    );
    a.apply(Action::GoTo(Step::Simulate));
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    assert!(a.job(JobKind::Simulate).is_none(), "nothing runs");
    assert!(
        a.status.text.contains("needs u ≈ 43.1, range 0–40")
            && a.status.text.contains("u₀ = 12.3 centres it"),
        "{:?}",
        a.status
    );
    // At that operating point it runs.
    a.apply(Action::SetField(FieldId::SIM_U0, "12.3".into()));
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    if matches!(a.dialog, Some(Dialog::LongJob { .. })) {
        a.apply(Action::Confirm(true));
    }
    assert!(a.job(JobKind::Simulate).is_some(), "{:?}", a.status);
    assert!(a.wait_for_jobs(Duration::from_secs(120)), "{:?}", a.status);
}
