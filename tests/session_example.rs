//! `sessions/example.json` is the default thesis scenario with every step run, regenerated
//! here and compared byte for byte (the file carries no timestamps and is generated
//! deterministically; `softpid_version` is compared too, so a version bump means
//! regenerating it). Regenerate with
//! `SOFTPID_REGENERATE_EXAMPLE=1 cargo test --test session_example`.
//!
//! Also: the committed file loads without warnings, and re-running its steps from its
//! settings and seeds reproduces its stored data and results bit for bit.
#![allow(clippy::unwrap_used)]

use softpid::session::{Session, pipeline};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/example.json");

fn example() -> Session {
    pipeline::example_session().unwrap()
}

#[test]
fn committed_example_is_the_regenerated_default_scenario() {
    let text = example().to_json_string().unwrap();
    if std::env::var_os("SOFTPID_REGENERATE_EXAMPLE").is_some() {
        std::fs::write(EXAMPLE, &text).unwrap();
    }
    let committed = std::fs::read_to_string(EXAMPLE).unwrap();
    assert!(
        committed == text,
        "sessions/example.json differs from the regenerated scenario; run SOFTPID_REGENERATE_EXAMPLE=1 cargo test --test session_example"
    );
}

#[test]
fn committed_example_loads_and_reproduces_bit_for_bit() {
    let (s, warnings) = Session::load(EXAMPLE).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert!(s.experiment.dataset.is_some());
    assert!(s.identification.model.is_some());
    let table = s.identification.order_table.as_ref().unwrap();
    assert!(table.recommended.is_some());
    assert!(s.controller.result.is_some());
    assert!(s.verification.result.is_some() && s.verification.adopted.is_some());
    pipeline::check_reproducible(&s).unwrap();
    // Bit for bit: every step re-run from the default scenario serialises to exactly the
    // file's bytes. (`run_all` on the loaded file would verify the adopted controller as the
    // user's row — the Tune settings hold it after the adoption — so it starts from the
    // scenario, as the file was made.)
    let again = pipeline::example_session().unwrap();
    assert_eq!(
        again.to_json_string().unwrap(),
        std::fs::read_to_string(EXAMPLE).unwrap()
    );
}
