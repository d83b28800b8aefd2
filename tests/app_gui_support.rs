//! What the desktop window added to the app core: `SetLocusGain` (dragging a closed-loop
//! pole along the root locus), `PromptText` (a text box or file dialog filling the open
//! prompt) and the jobs' `Waker`. Driven headlessly, as a front end would.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use softpid::app::{Action, App, FieldId, Level, Step, Waker};
use softpid::control::LocusGain;
use softpid::ident::Model;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The app on the Tune step with the ARMAX(2) test model and Ziegler–Nichols gains.
fn tuned(dir: &std::path::Path) -> App {
    let m: Model = common::closedloop_model("armax2");
    let mut a = App::with_assets(root().join("assets/fingers"), dir.join("sessions"));
    a.autosave_enabled = false;
    a.apply(Action::UseModel(Box::new(m)));
    a.apply(Action::GoTo(Step::Tune));
    let i = a
        .fields(Step::Tune)
        .iter()
        .position(|f| f.id == FieldId::RULE)
        .unwrap();
    a.apply(Action::Select(i));
    a.apply(Action::Activate);
    assert!(a.tune.cfg.kp > 0.0);
    a
}

#[test]
fn overall_locus_gain_scales_every_pid_gain() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = tuned(tmp.path());
    let (kp, ki, kd) = (a.tune.cfg.kp, a.tune.cfg.ki, a.tune.cfg.kd);
    a.apply(Action::SetLocusGain(0.5));
    assert!((a.tune.cfg.kp - 0.5 * kp).abs() < 1e-12 * kp);
    assert!((a.tune.cfg.ki - 0.5 * ki).abs() < 1e-12 * ki.abs().max(1.0));
    assert!((a.tune.cfg.kd - 0.5 * kd).abs() < 1e-12 * kd.abs().max(1.0));
    assert_eq!(a.tune.method.to_string(), "manual");
    assert!(
        !a.done[Step::Tune.index()],
        "a gain change invalidates the Tune step"
    );
    // The session's controller follows the working copy.
    let r = a.session.controller.result.as_ref().unwrap();
    assert!((r.pid.kp - 0.5 * kp).abs() < 1e-12 * kp);
}

#[test]
fn kp_locus_gain_sets_kp_only() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = tuned(tmp.path());
    a.apply(Action::SetField(FieldId::LOCUS_GAIN, "kp".into()));
    assert_eq!(a.tune.locus_gain, LocusGain::Kp);
    let (ki, kd) = (a.tune.cfg.ki, a.tune.cfg.kd);
    a.apply(Action::SetLocusGain(0.123));
    assert_eq!(a.tune.cfg.kp, 0.123);
    assert_eq!((a.tune.cfg.ki, a.tune.cfg.kd), (ki, kd));
    assert!((a.tune_view.as_ref().unwrap().locus_k - 0.123).abs() < 1e-15);
}

#[test]
fn negative_or_non_finite_locus_gain_is_rejected_with_a_message() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = tuned(tmp.path());
    let kp = a.tune.cfg.kp;
    for k in [-1.0, f64::NAN, f64::INFINITY] {
        a.apply(Action::SetLocusGain(k));
        assert_eq!(a.tune.cfg.kp, kp);
        assert_eq!(a.status.level, Level::Error);
    }
}

#[test]
fn locus_gain_without_a_model_is_rejected() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = App::with_assets(root().join("assets/fingers"), tmp.path().join("sessions"));
    a.apply(Action::SetLocusGain(1.0));
    assert_eq!(a.status.level, Level::Error);
    assert!(a.status.text.contains("no model"));
}

#[test]
fn nearest_locus_point_gives_back_the_gain_of_a_branch_point() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tuned(tmp.path());
    let v = a.tune_view.as_ref().unwrap();
    assert_eq!(v.locus_gains.len(), v.branches[0].len());
    for (b, branch) in v.branches.iter().enumerate() {
        let j = branch.len() / 3;
        let (re, im) = branch[j];
        let p = v.nearest_on_locus(re, im, Some(b)).unwrap();
        assert!(p.distance < 1e-12);
        assert!((p.k - v.locus_gains[j]).abs() < 1e-9 * v.locus_gains[j].max(1.0));
        assert_eq!(p.branch, b);
    }
    // The design's own poles sit on the locus at K = locus_k.
    for (re, im) in v.closed_loop_poles() {
        let p = v.nearest_on_locus(re, im, None).unwrap();
        assert!(
            p.distance < 1e-2,
            "pole {re}+{im}j is {} off the locus",
            p.distance
        );
    }
    assert!(
        v.nearest_on_locus(0.0, 0.0, Some(v.branches.len()))
            .is_none()
    );
}

#[test]
fn prompt_text_replaces_the_open_prompt_buffer_and_the_save_job_wakes_the_front_end() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = tuned(tmp.path());
    a.apply(Action::GoTo(Step::Report));
    let i = a
        .fields(Step::Report)
        .iter()
        .position(|f| f.id == FieldId::SAVE_AS)
        .unwrap();
    a.apply(Action::Select(i));
    a.apply(Action::Activate);
    assert!(a.prompt.is_some());
    let file = tmp.path().join("typed.json");
    a.apply(Action::PromptText(file.display().to_string()));
    assert_eq!(
        a.prompt.as_ref().unwrap().buffer,
        file.display().to_string()
    );
    // The save runs as a job; its messages wake the front end.
    let wakes = Arc::new(AtomicUsize::new(0));
    let w = wakes.clone();
    a.waker = Waker::new(move || {
        w.fetch_add(1, Ordering::Relaxed);
    });
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(std::time::Duration::from_secs(30)));
    assert!(file.is_file());
    assert!(
        wakes.load(Ordering::Relaxed) >= 1,
        "the finished job woke the front end"
    );
    // Without an open prompt the action does nothing.
    a.apply(Action::PromptText("ignored".into()));
    assert!(a.prompt.is_none());
}
