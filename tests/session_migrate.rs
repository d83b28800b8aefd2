//! Schema migration: a schema-0 file (the prototype layout, `tests/session_data/v0.json`)
//! loads as a v1 session with every field moved into its step, says so in a warning, and
//! saves as schema version 1; a v1 save of it loads back unchanged.
#![allow(clippy::unwrap_used)]

use softpid::control::Gains;
use softpid::session::{DataSource, SCHEMA_VERSION, Session, TuningMethod};

const V0: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/session_data/v0.json");

#[test]
fn schema_0_file_migrates_to_the_current_schema() {
    let (s, warnings) = Session::load(V0).unwrap();
    assert_eq!(s.schema_version, SCHEMA_VERSION);
    assert_eq!(s.name, "prototype");
    assert_eq!(
        s.finger.source.as_deref(),
        Some("assets/fingers/somo-finger.toml")
    );
    assert_eq!(
        s.finger.definition,
        softpid::plant::FingerDef::default_finger()
    );
    assert_eq!(s.experiment.source, DataSource::Generated);
    assert_eq!(s.experiment.dataset.as_ref().unwrap().len(), 60);
    assert!(s.identification.model.is_some());
    assert_eq!(
        s.controller.settings.method,
        TuningMethod::Manual {
            gains: Gains {
                kp: 0.2,
                ki: 1.5,
                kd: 0.004
            }
        }
    );
    assert!(s.controller.settings.extra_integrator);
    assert!(s.controller.result.is_none());
    let paths: Vec<&str> = warnings.iter().map(|w| w.path.as_str()).collect();
    assert!(paths.contains(&"schema_version"), "{warnings:?}");
    // Schema 3: a finger without an input range gets the default finger's, and says so.
    assert_eq!(
        s.finger.range_source,
        softpid::session::RangeSource::Migrated
    );
    assert!(
        s.finger.range_words().contains("input range 0–40"),
        "{}",
        s.finger.range_words()
    );
    assert!(
        warnings
            .iter()
            .any(|w| w.path == "finger.definition.actuation"
                && w.message.contains("predates input ranges")),
        "{warnings:?}"
    );
    assert!(
        paths.contains(&"controller.settings.method"),
        "{warnings:?}"
    );

    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("migrated.json");
    s.save(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(
        text.contains("\"schema_version\": 3"),
        "saved as the current schema"
    );
    assert!(
        paths.contains(&"verification"),
        "v1 → v2 says the controller is not verified: {warnings:?}"
    );
    let (back, w2) = Session::load(&p).unwrap();
    assert!(w2.is_empty(), "{w2:?}");
    assert_eq!(back, s);
}

#[test]
fn saving_over_a_schema_0_file_keeps_it_as_the_backup() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("old.json");
    std::fs::copy(V0, &p).unwrap();
    let (s, _) = Session::load(&p).unwrap();
    s.save(&p).unwrap();
    let bak = softpid::session::store::backup_path(&p);
    assert_eq!(std::fs::read(bak).unwrap(), std::fs::read(V0).unwrap());
}
