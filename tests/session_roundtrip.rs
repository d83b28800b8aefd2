//! Session files: save → load gives the same session, a second save is byte-identical,
//! the `.bak` keeps the previous version, and a stored experiment re-runs bit for bit.
#![allow(clippy::unwrap_used)]

use softpid::session::{Session, pipeline, store};

#[test]
fn default_scenario_with_experiment_round_trips_and_resaves_identically() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sessions").join("thesis.json");
    let mut s = Session::default_scenario();
    pipeline::run_experiment(&mut s).unwrap();
    s.save(&path).unwrap();
    let first = std::fs::read(&path).unwrap();
    let (back, warnings) = Session::load(&path).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(back, s);
    back.save(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), first);
    assert_eq!(std::fs::read(store::backup_path(&path)).unwrap(), first);
    pipeline::check_reproducible(&back).unwrap();
}

#[test]
fn autosave_writes_only_when_the_session_changed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("auto.json");
    let mut s = Session::default_scenario();
    let mut auto = softpid::session::Autosave::new(&path);
    assert!(auto.after_step(&s).unwrap(), "first save writes");
    assert!(!auto.after_step(&s).unwrap(), "unchanged: no write");
    s.notes = "after the experiment".into();
    assert!(auto.after_step(&s).unwrap());
    assert_eq!(
        Session::load(&path).unwrap().0.notes,
        "after the experiment"
    );
    assert!(store::backup_path(&path).exists());
}

#[test]
fn default_path_is_in_sessions_with_a_safe_stem_and_touch_sets_times() {
    let mut s = Session::default_scenario();
    assert_eq!(
        s.default_path(),
        std::path::Path::new("sessions/thesis.json")
    );
    s.name = "my finger / run 2".into();
    assert_eq!(
        s.default_path(),
        std::path::Path::new("sessions/my_finger___run_2.json")
    );
    s.touch();
    let created = s.timestamps.created.clone().unwrap();
    assert!(created.ends_with('Z') && created.len() == 20, "{created}");
    s.validate().unwrap();
}

#[test]
fn non_finite_values_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.json");
    let mut s = Session::default_scenario();
    s.experiment.design.low = f64::NAN;
    let e = s.save(&path).unwrap_err().to_string();
    assert!(
        e.contains("experiment.design.low: expected a finite number"),
        "{e}"
    );
    assert!(!path.exists());
}
