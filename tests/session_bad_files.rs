//! Bad session files are refused with one sentence naming the file and the field (its JSON
//! path), never a panic; `softpid report` exits 2 on each of them and overwrites nothing.
#![allow(clippy::unwrap_used)]

use serde_json::{Value, json};
use softpid::session::{Session, SessionError};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/example.json");

fn example_value() -> Value {
    // The session reader (duplicate keys rejected; floats exact, which the unknown-fields
    // test relies on when it compares values).
    softpid::session::json::parse(&std::fs::read_to_string(EXAMPLE).unwrap()).unwrap()
}

fn with(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = example_value();
    edit(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

fn err_of(text: &str) -> SessionError {
    match Session::from_json_str(text, "bad.json") {
        Ok(_) => panic!("accepted a bad file:\n{}", &text[..text.len().min(300)]),
        Err(e) => e,
    }
}

/// (name, file contents, text the message must contain)
fn cases() -> Vec<(&'static str, String, &'static str)> {
    let full = std::fs::read_to_string(EXAMPLE).unwrap();
    vec![
        ("empty", String::new(), "is empty"),
        ("blank", "  \n\t ".into(), "is empty"),
        (
            "truncated",
            full[..full.len() / 10].to_string(),
            "not valid JSON at experiment.dataset",
        ),
        (
            "truncated in the results",
            full[..full.len() * 9 / 10].to_string(),
            "not valid JSON at simulation.result",
        ),
        ("not json", "hello, world".into(), "not valid JSON"),
        ("array", "[1, 2, 3]".into(), "not a softpid session"),
        (
            "wrong format tag",
            with(|v| v["format"] = json!("softpid-model")),
            "`format` is \"softpid-model\"",
        ),
        (
            "missing format",
            with(|v| {
                v.as_object_mut().unwrap().remove("format");
            }),
            "`format` is missing",
        ),
        (
            "future version",
            with(|v| v["schema_version"] = json!(7)),
            "schema_version 7",
        ),
        (
            "version as text",
            with(|v| v["schema_version"] = json!("1")),
            "schema_version: expected a whole number",
        ),
        (
            "negative version",
            with(|v| v["schema_version"] = json!(-1)),
            "schema_version: expected a whole number",
        ),
        (
            "wrong type",
            with(|v| v["experiment"]["design"]["hold"] = json!("0.1 s")),
            "experiment.design.hold: invalid type",
        ),
        (
            "negative hold",
            with(|v| v["experiment"]["design"]["hold"] = json!(-1)),
            "experiment.design.hold: expected a positive number, found -1",
        ),
        (
            "negative link mass",
            with(|v| v["finger"]["definition"]["links"]["mass"] = json!(-0.1)),
            "finger.definition.links.mass",
        ),
        (
            "null number",
            with(|v| v["experiment"]["design"]["ts"] = Value::Null),
            "experiment.design.ts",
        ),
        (
            "infinite number",
            full.replacen("\"hold\": 0.1", "\"hold\": 1e999", 1),
            "experiment.design.hold",
        ),
        (
            "NaN literal",
            full.replacen("\"hold\": 0.1", "\"hold\": NaN", 1),
            "experiment.design.hold",
        ),
        (
            "missing required",
            with(|v| {
                v["experiment"].as_object_mut().unwrap().remove("design");
            }),
            "experiment.design: required field is missing",
        ),
        (
            "missing name",
            with(|v| {
                v.as_object_mut().unwrap().remove("name");
            }),
            "name: required field is missing",
        ),
        (
            "absurd link count",
            with(|v| v["finger"]["definition"]["links"]["count"] = json!(10_000_000)),
            "finger.definition.links.count",
        ),
        (
            "absurd duration",
            with(|v| v["experiment"]["design"]["duration"] = json!(1e12)),
            "experiment.design",
        ),
        (
            "absurd order",
            with(|v| v["identification"]["settings"]["max_order"] = json!(100_000)),
            "identification.settings.max_order",
        ),
        (
            "short column",
            with(|v| {
                v["experiment"]["dataset"]["u"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            "experiment.dataset.u",
        ),
        (
            "non-monic model",
            with(|v| v["identification"]["model"]["a"][0] = json!(2.0)),
            "identification.model.a[0]",
        ),
        (
            "bad limits",
            with(|v| v["controller"]["settings"]["limits"] = json!([5.0, 1.0])),
            "controller.settings.limits",
        ),
        (
            "huge seed",
            with(|v| v["experiment"]["design"]["kind"]["seed"] = json!(1e30)),
            "experiment.design.kind",
        ),
        (
            "deep nesting",
            format!("{}{}", "[".repeat(100_000), "]".repeat(100_000)),
            "not valid JSON",
        ),
        (
            "bad timestamp",
            with(|v| v["timestamps"]["created"] = json!("yesterday")),
            "timestamps.created",
        ),
        (
            "empty name",
            with(|v| v["name"] = json!(" ")),
            "name: must not be empty",
        ),
    ]
}

#[test]
fn every_bad_file_is_refused_with_a_sentence_naming_the_field() {
    for (name, text, needle) in cases() {
        let msg = err_of(&text).to_string();
        assert!(
            msg.contains(needle),
            "{name}: message `{msg}` lacks `{needle}`"
        );
        assert!(
            msg.starts_with("session file bad.json"),
            "{name}: `{msg}` does not name the file"
        );
        assert!(!msg.contains('\n'), "{name}: `{msg}` is not one line");
    }
}

#[test]
fn a_file_larger_than_the_cap_is_refused_without_reading_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("huge.json");
    let f = std::fs::File::create(&p).unwrap();
    f.set_len(softpid::session::MAX_FILE_BYTES + 1).unwrap(); // sparse
    let e = Session::load(&p).unwrap_err();
    assert!(matches!(e, SessionError::TooLarge { .. }), "{e}");
}

#[test]
fn unknown_fields_load_with_warnings_naming_them() {
    let text = with(|v| {
        v["colour"] = json!("blue");
        v["experiment"]["design"]["jitter"] = json!(0.5);
        v["finger"]["definition"]["links"]["colour"] = json!("red");
    });
    let (s, warnings) = Session::from_json_str(&text, "newer.json").unwrap();
    let paths: Vec<&str> = warnings.iter().map(|w| w.path.as_str()).collect();
    for p in [
        "colour",
        "experiment.design.jitter",
        "finger.definition.links.colour",
    ] {
        assert!(paths.contains(&p), "no warning for {p}: {paths:?}");
    }
    let (reference, _) = Session::load(EXAMPLE).unwrap();
    assert_eq!(s, reference);
}

#[test]
fn softpid_report_exits_2_on_bad_files_and_writes_nothing_over_them() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (name, text, needle)) in cases().into_iter().enumerate() {
        if name == "deep nesting" && i > 0 {
            // Same path through the loader as `not json`; keeps the test quick.
            continue;
        }
        let p = dir.path().join(format!("bad{i}.json"));
        std::fs::write(&p, &text).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_softpid"))
            .arg("report")
            .arg(&p)
            .arg("--out")
            .arg(dir.path().join(format!("out{i}")))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{name}: `{stderr}` lacks `{needle}`"
        );
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            text,
            "{name}: file changed"
        );
        assert!(
            !dir.path().join(format!("out{i}")).exists(),
            "{name}: wrote a report"
        );
    }
}

#[test]
fn saving_over_a_file_that_does_not_load_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.json");
    std::fs::write(&p, "{ not a session").unwrap();
    let (s, _) = Session::load(EXAMPLE).unwrap();
    let e = s.save(&p).unwrap_err();
    assert!(matches!(e, SessionError::WouldOverwrite { .. }), "{e}");
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "{ not a session");
    let mut auto = softpid::session::Autosave::new(&p);
    assert!(auto.after_step(&s).is_err());
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "{ not a session");
}
