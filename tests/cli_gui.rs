//! `softpid gui`: without the `gui` feature it says how to build the window (exit 2); with
//! it, a bad session file is the same exit-2 sentence as `softpid tui` gives, before any
//! window opens.
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn softpid(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_softpid"))
        .args(args)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[cfg(not(feature = "gui"))]
#[test]
fn gui_without_the_feature_says_how_to_build_it() {
    let (code, err) = softpid(&["gui"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("cargo build --release --features gui"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "one sentence: {err}");
}

#[test]
fn gui_with_a_missing_session_file_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nope.json");
    let (code, err) = softpid(&["gui", missing.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    if cfg!(feature = "gui") {
        let (tui_code, tui_err) = softpid(&["tui", missing.to_str().unwrap()]);
        assert_eq!(tui_code, 2);
        assert_eq!(err, tui_err, "the same sentence as the terminal UI");
    }
}
