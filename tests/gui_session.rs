//! Sessions in the desktop window, headless (egui_kittest): quitting with unsaved changes
//! asks first, and a session saved elsewhere opens through the Open… path bar.
#![cfg(feature = "gui")]
#![allow(clippy::unwrap_used)]

mod gui_common;

use std::time::Duration;

use gui_common::{app_in, click, harness, settle, type_into};
use softpid::app::{Action, Dialog, Step};
use softpid::ident::Model;
use softpid::session::Session;

#[test]
fn quitting_with_unsaved_changes_asks_first() {
    let tmp = tempfile::tempdir().unwrap();
    let mut h = harness(app_in(tmp.path()));
    type_into(&mut h, "links N", "4");
    assert!(h.state().app.dirty);
    click(&mut h, "Quit");
    assert_eq!(h.state().app.dialog, Some(Dialog::ConfirmQuit));
    click(&mut h, "No");
    assert!(h.state().app.dialog.is_none());
    assert!(!h.state().app.should_quit);
    click(&mut h, "Quit");
    click(&mut h, "Yes");
    assert!(h.state().app.should_quit);
}

#[test]
fn a_saved_session_opens_through_the_path_bar() {
    let tmp = tempfile::tempdir().unwrap();
    // A session with a model and a tuned controller, saved by the app core.
    let m: Model = gui_common::model("armax2");
    let file = tmp.path().join("other.json");
    let mut a = app_in(tmp.path());
    a.apply(Action::UseModel(Box::new(m)));
    a.apply(Action::SetField(softpid::app::FieldId::KP, "0.3".into()));
    a.session.name = "other".into();
    a.apply(Action::GoTo(Step::Report));
    let i = a
        .fields(Step::Report)
        .iter()
        .position(|f| f.id == softpid::app::FieldId::SAVE_AS)
        .unwrap();
    a.apply(Action::Select(i));
    a.apply(Action::Activate);
    a.apply(Action::PromptText(file.display().to_string()));
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(30)));
    assert!(file.is_file());

    // A fresh window on the default scenario opens it.
    let mut h = harness(app_in(tmp.path()));
    click(&mut h, "8 Report");
    click(&mut h, "Open…");
    assert!(h.state().app.prompt.is_some());
    type_into(&mut h, "prompt text", &file.display().to_string());
    click(&mut h, "OK");
    assert!(settle(&mut h, Duration::from_secs(10)));
    let app = &h.state().app;
    assert_eq!(app.session_path.as_deref(), Some(file.as_path()));
    assert_eq!(app.session.name, "other");
    assert_eq!(app.tune.cfg.kp, 0.3);
    let (s, _) = Session::load(&file).unwrap();
    assert_eq!(s.controller.result.unwrap().pid.kp, app.tune.cfg.kp);
}
