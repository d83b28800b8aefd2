//! The desktop window driven headlessly by egui_kittest (no GPU): a click-through of the
//! steps on the default scenario — the experiment, the identification, the model choice in
//! the order table, Ziegler–Nichols then a typed kp, the live simulation to its end — and a
//! session saved through the Save-as prompt, checked against the app's state; and the Verify
//! step: the candidate table on the finger, a row adopted by a click and by Adopt recommended.
#![cfg(feature = "gui")]
#![allow(clippy::unwrap_used)]

mod gui_common;

use std::time::Duration;

use egui_kittest::kittest::Queryable;
use gui_common::{app_in, click, click_containing, frames, harness, settle, type_into};
use softpid::app::{Speed, Step};
use softpid::session::Session;
use softpid::sim::RunOutcome;

#[test]
fn clicks_through_every_step_runs_the_simulation_to_the_end_and_saves_the_session() {
    let tmp = tempfile::tempdir().unwrap();
    let mut h = harness(app_in(tmp.path()));
    assert_eq!(h.state().app.step, Step::Finger);

    // 1 Finger: accept the built-in finger.
    click(&mut h, "Use this finger");
    assert!(h.state().app.done[Step::Finger.index()]);
    assert_eq!(h.state().app.step, Step::Experiment);

    // 2 Experiment: a shorter design, typed into its field, run in the background.
    type_into(&mut h, "duration", "4");
    assert_eq!(h.state().app.session.experiment.design.duration, 4.0);
    click(&mut h, "Run experiment");
    assert!(
        h.state().app.busy(),
        "the experiment runs off the UI thread"
    );
    assert!(settle(&mut h, Duration::from_secs(60)));
    let n = h
        .state()
        .app
        .session
        .experiment
        .dataset
        .as_ref()
        .unwrap()
        .len();
    assert_eq!(n, 650);
    assert!(h.state().app.done[Step::Experiment.index()]);

    // 3 Identify: ARMAX orders 1–3, one trial; then another order chosen in the table.
    click(&mut h, "3 Identify");
    type_into(&mut h, "max order", "3");
    type_into(&mut h, "trials", "1");
    click(&mut h, "Run identification");
    assert!(settle(&mut h, Duration::from_secs(120)));
    let app = &h.state().app;
    let t = app.session.identification.order_table.as_ref().unwrap();
    assert_eq!(t.rows.len(), 3);
    assert_eq!(app.chosen_order, t.recommended.as_ref().map(|r| r.n));
    // Another row than the recommended one, picked by hand.
    let rec = t.recommended.as_ref().unwrap().n;
    let pick = if rec == 2 { 3 } else { 2 };
    click_containing(&mut h, &format!("order {pick}"));
    assert!(settle(&mut h, Duration::from_secs(60)));
    assert_eq!(h.state().app.chosen_order, Some(pick));
    assert_eq!(
        h.state().app.session.identification.settings.order,
        Some(pick)
    );

    // 4 Validate: the checks on fresh data, then accept.
    click(&mut h, "4 Validate");
    assert!(h.state().app.validate_view.as_ref().unwrap().fresh);
    click(&mut h, "Accept model");
    assert!(h.state().app.done[Step::Validate.index()]);
    assert_eq!(h.state().app.step, Step::Tune);

    // 5 Tune: Ziegler–Nichols, then kp typed into its field, then accept.
    click(&mut h, "Apply rule");
    let ku = h
        .state()
        .app
        .tune_view
        .as_ref()
        .unwrap()
        .ultimate
        .unwrap()
        .ku;
    let kp_zn = h.state().app.tune.cfg.kp;
    assert!(
        (kp_zn - 0.6 * ku).abs() < 1e-9 * ku,
        "kp {kp_zn} after the rule, ku {ku}; status: {}",
        h.state().app.status.text
    );
    let kp = format!("{}", 0.5 * ku);
    type_into(&mut h, "kp", &kp);
    assert_eq!(h.state().app.tune.cfg.kp, 0.5 * ku);
    assert_eq!(h.state().app.tune.method.to_string(), "manual");
    assert!(
        h.state()
            .app
            .tune_view
            .as_ref()
            .unwrap()
            .analysis
            .as_ref()
            .unwrap()
            .stable,
        "kp = ku/2 keeps the loop stable"
    );
    click(&mut h, "Accept controller");
    assert_eq!(
        h.state().app.step,
        Step::Verify,
        "accepting goes on to Verify"
    );

    // 7 Simulate (the Tune controller; Verify has its own test below): speed to max (click
    // the speed twice), run to the end.
    click(&mut h, "7 Simulate");
    click(&mut h, "1×");
    click(&mut h, "10×");
    assert_eq!(h.state().app.sim.speed, Speed::Max);
    click(&mut h, "Run ▶");
    assert!(h.state().app.busy());
    assert!(
        settle(&mut h, Duration::from_secs(180)),
        "the live run ends"
    );
    let sim = &h.state().app.sim;
    assert_eq!(sim.status, Some(RunOutcome::Finished));
    assert_eq!(sim.samples.len(), sim.total);
    assert!(sim.metrics.is_some());
    assert!(
        !sim.chain.is_empty(),
        "the finger drawing moved with the run"
    );
    assert!(h.state().app.done[Step::Simulate.index()]);

    // 8 Report: Save as… with a typed path.
    click(&mut h, "8 Report");
    click(&mut h, "Save as…");
    assert!(h.state().app.prompt.is_some());
    let file = tmp.path().join("walk.json");
    type_into(&mut h, "prompt text", &file.display().to_string());
    click(&mut h, "OK");
    assert!(settle(&mut h, Duration::from_secs(30)));
    frames(&mut h, 2);
    assert!(file.is_file(), "session written");
    let app = &h.state().app;
    assert!(!app.dirty);
    assert_eq!(app.session_path.as_deref(), Some(file.as_path()));

    // The saved file holds what the window showed.
    let (s, _warnings) = Session::load(&file).unwrap();
    assert_eq!(s.experiment.dataset.as_ref().unwrap().len(), 650);
    assert_eq!(s.identification.settings.order, Some(pick));
    assert_eq!(
        s.identification.model.as_ref().unwrap(),
        app.session.identification.model.as_ref().unwrap()
    );
    let pid = &s.controller.result.as_ref().unwrap().pid;
    assert_eq!(pid.kp, 0.5 * ku);
    assert_eq!((pid.ki, pid.kd), (app.tune.cfg.ki, app.tune.cfg.kd));
    let r = s.simulation.result.as_ref().unwrap();
    let m = app.sim.metrics.as_ref().unwrap();
    assert_eq!(r.controller.metrics.main.rmse, m.main.rmse);
}

/// The default scenario with a short experiment and ARMAX orders 1–3 on one trial, run
/// headlessly: the Tune step holds the Ziegler–Nichols design.
fn identified(dir: &std::path::Path) -> softpid::app::App {
    use softpid::app::{Action, FieldId};
    let mut a = app_in(dir);
    a.autosave_enabled = false;
    let press = |a: &mut softpid::app::App, id: FieldId| {
        let i = a.fields(a.step).iter().position(|f| f.id == id).unwrap();
        a.apply(Action::Select(i));
        a.apply(Action::Activate);
    };
    a.apply(Action::GoTo(Step::Experiment));
    a.apply(Action::SetField(FieldId::DURATION, "4".into()));
    press(&mut a, FieldId::RUN_EXPERIMENT);
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    a.apply(Action::GoTo(Step::Identify));
    a.apply(Action::SetField(FieldId::MAX_ORDER, "3".into()));
    a.apply(Action::SetField(FieldId::TRIALS, "1".into()));
    press(&mut a, FieldId::RUN_IDENTIFY);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    assert!(a.session.controller.result.is_some(), "{:?}", a.status);
    a.apply(Action::GoTo(Step::Tune));
    a
}

#[test]
fn verify_runs_every_candidate_and_a_click_on_a_row_or_adopt_recommended_sets_the_controller() {
    use softpid::session::AdoptionKind;
    let tmp = tempfile::tempdir().unwrap();
    let mut h = harness(identified(tmp.path()));
    // Accepting the controller goes on to Verify.
    click(&mut h, "Accept controller");
    assert_eq!(h.state().app.step, Step::Verify);
    click(&mut h, "Run verification on the finger");
    assert!(
        h.state().app.busy(),
        "the verification runs off the UI thread"
    );
    frames(&mut h, 2);
    assert!(
        h.query_by_label_contains("verifying on the finger")
            .is_some(),
        "a progress bar while it runs"
    );
    assert!(settle(&mut h, Duration::from_secs(300)));
    let v = h.state().app.session.verification.result.clone().unwrap();
    let rec = v.recommended.expect("a candidate qualifies");
    assert_eq!(h.state().app.selected_candidate(), Some(rec));

    // A click on a neighbouring row adopts the user's choice.
    let other = if rec > 0 { rec - 1 } else { rec + 1 };
    let name = &v.candidates[other].candidate.name;
    click(&mut h, name);
    let app = &h.state().app;
    let ad = app.session.verification.adopted.as_ref().unwrap();
    assert_eq!(ad.kind, AdoptionKind::ChosenByUser);
    assert_eq!(ad.candidate, Some(other));
    assert_eq!(app.tune.cfg, v.candidates[other].candidate.config);
    assert_eq!(
        app.session.controller.result.as_ref().unwrap().pid,
        v.candidates[other].candidate.config
    );

    // [Adopt recommended], then a click on the recommended (*) row: the same controller.
    let c = &v.candidates[rec];
    click(&mut h, "Adopt recommended");
    let app = &h.state().app;
    let ad = app.session.verification.adopted.as_ref().unwrap();
    assert_eq!(ad.kind, AdoptionKind::Recommended);
    assert!(ad.verified);
    assert_eq!(app.tune.cfg, c.candidate.config);
    assert_eq!(
        app.session.controller.result.as_ref().unwrap().pid,
        c.candidate.config
    );
    assert!(app.done[Step::Verify.index()]);
    click(&mut h, &format!("*√ {}", c.candidate.name));
    let app = &h.state().app;
    assert_eq!(
        app.session.verification.adopted.as_ref().unwrap().candidate,
        Some(rec)
    );
    assert_eq!(app.tune.cfg, c.candidate.config);
    assert!(
        app.status
            .text
            .starts_with(&format!("adopted {}", c.candidate.name)),
        "{}",
        app.status.text
    );

    // Tune shows the adopted controller.
    click(&mut h, "5 Tune");
    assert!(
        h.query_by_label_contains(&format!("adopted in Verify: {}", c.candidate.name))
            .is_some()
    );

    // 8 Report: export the report; its C file carries the adopted gains.
    click(&mut h, "8 Report");
    click(&mut h, "Export report…");
    assert!(h.state().app.prompt.is_some());
    let dir = tmp.path().join("report");
    type_into(&mut h, "prompt text", &dir.display().to_string());
    click(&mut h, "OK");
    assert!(settle(&mut h, Duration::from_secs(60)));
    let src = std::fs::read_to_string(dir.join("softpid_controller.c")).unwrap();
    let define = |name: &str| -> f64 {
        src.lines()
            .find(|l| l.starts_with(&format!("#define {name} ")))
            .and_then(|l| l.split_whitespace().nth(2))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no {name} in the exported C"))
    };
    let g = &c.candidate.config;
    assert_eq!(
        [
            define("SOFTPID_KP"),
            define("SOFTPID_KI"),
            define("SOFTPID_KD")
        ],
        [g.kp, g.ki, g.kd],
        "the exported C is the adopted controller"
    );
}
