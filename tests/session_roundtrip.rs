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
