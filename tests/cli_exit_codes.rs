//! One exit-code rule for every subcommand: the same bad session file given to `softpid
//! simulate --session`, `softpid report` and `softpid tui` exits with the same code (2: the
//! input is at fault) and the same one-sentence message naming the file and the field, and
//! leaves the file as it was.
#![allow(clippy::unwrap_used)]

use serde_json::{Value, json};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/example.json");

fn example_with(edit: impl FnOnce(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(EXAMPLE).unwrap()).unwrap();
    edit(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

/// (name, file contents, text the message must contain)
fn bad_sessions() -> Vec<(&'static str, String, &'static str)> {
    vec![
        ("not json", "hello, world".into(), "not valid JSON"),
        (
            "negative hold",
            example_with(|v| v["experiment"]["design"]["hold"] = json!(-1.0)),
            "experiment.design.hold",
        ),
        (
            "future schema",
            example_with(|v| v["schema_version"] = json!(99)),
            "schema",
        ),
    ]
}

/// Exit code and stderr of `softpid ARGS`.
fn softpid(args: &[&std::ffi::OsStr]) -> (Option<i32>, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_softpid"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_bad_session_gets_the_same_exit_code_and_sentence_from_simulate_report_and_tui() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (name, text, needle)) in bad_sessions().into_iter().enumerate() {
        let p = dir.path().join(format!("bad{i}.json"));
        std::fs::write(&p, &text).unwrap();
        let out = dir.path().join(format!("report{i}"));
        let runs = [
            (
                "simulate",
                softpid(&["simulate".as_ref(), "--session".as_ref(), p.as_os_str()]),
            ),
            (
                "report",
                softpid(&[
                    "report".as_ref(),
                    p.as_os_str(),
                    "--out".as_ref(),
                    out.as_os_str(),
                ]),
            ),
            ("tui", softpid(&["tui".as_ref(), p.as_os_str()])),
        ];
        for (cmd, (code, stderr)) in &runs {
            assert_eq!(*code, Some(2), "{name}: softpid {cmd}: {stderr}");
            assert!(
                stderr.contains(needle),
                "{name}: softpid {cmd}: `{stderr}` lacks `{needle}`"
            );
            assert!(
                stderr.contains(&p.display().to_string()),
                "{name}: softpid {cmd} does not name the file: {stderr}"
            );
            assert!(!stderr.contains("panicked"), "{name}: {cmd}: {stderr}");
        }
        let first = &runs[0].1.1;
        for (cmd, (_, stderr)) in &runs[1..] {
            assert_eq!(
                stderr, first,
                "{name}: softpid {cmd} says it differently from softpid simulate"
            );
        }
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            text,
            "{name}: file changed"
        );
        assert!(!out.exists(), "{name}: wrote a report");
    }
}
