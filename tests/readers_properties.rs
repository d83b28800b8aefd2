//! Properties of every reader of a file a user hands in — the dataset CSV, the finger TOML,
//! the model JSON and the reference-signal CSV: on any text (the repository's own files with
//! random edits: a span replaced by random characters, a line dropped or doubled, a cut) the
//! reader never panics, and a refusal is one sentence that names the file; a valid dataset
//! round-trips exactly. Bounded (2000 cases per reader, about a second in all) and seeded: the same cases
//! on every run.
#![allow(clippy::unwrap_used)]

mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use softpid::experiment::{Dataset, ReadOptions, parse_csv_str, to_csv_string};
use softpid::plant::FingerDef;
use softpid::sim::Reference;

/// One random edit of a text: (kind, position as a fraction, length, replacement).
#[derive(Debug, Clone)]
struct Edit {
    kind: u8,
    at: f64,
    len: usize,
    with: String,
}

fn edit() -> impl Strategy<Value = Edit> {
    (
        0..4u8,
        0.0..1.0f64,
        0..40usize,
        prop_oneof![
            "[0-9eE+\\-.,#=\"\\[\\]{}: \\n]{0,12}",
            any::<String>(),
            Just(String::new()),
            Just("nan".to_string()),
            Just("1e400".to_string()),
            Just("\u{feff}".to_string()),
        ],
    )
        .prop_map(|(kind, at, len, with)| Edit {
            kind,
            at,
            len,
            with,
        })
}

/// `text` with the edits applied in turn (on char boundaries).
fn apply(text: &str, edits: &[Edit]) -> String {
    let mut s = text.to_string();
    for e in edits {
        let chars: Vec<char> = s.chars().collect();
        let n = chars.len();
        let i = ((e.at * n as f64) as usize).min(n);
        let j = (i + e.len).min(n);
        s = match e.kind {
            // Replace a span.
            0 => chars[..i]
                .iter()
                .chain(e.with.chars().collect::<Vec<_>>().iter())
                .chain(chars[j..].iter())
                .collect(),
            // Cut the text.
            1 => chars[..i].iter().collect(),
            // Drop or double the line at i.
            _ => {
                let lines: Vec<&str> = s.split('\n').collect();
                let k = ((e.at * lines.len() as f64) as usize).min(lines.len().saturating_sub(1));
                let mut out: Vec<&str> = Vec::new();
                for (m, l) in lines.iter().enumerate() {
                    if m != k || e.kind == 3 {
                        out.push(l);
                    }
                    if m == k && e.kind == 3 {
                        out.push(l);
                    }
                }
                out.join("\n")
            }
        };
    }
    s
}

fn config() -> Config {
    Config {
        cases: 2000,
        rng_seed: RngSeed::Fixed(17),
        failure_persistence: None,
        ..Config::default()
    }
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(common::data(rel)).unwrap()
}

/// A refusal is one sentence naming the file.
fn names_the_file(msg: &str, file: &str) -> Result<(), TestCaseError> {
    prop_assert!(msg.contains(file), "the error does not name {file}: {msg}");
    prop_assert!(!msg.contains('\n'), "more than one line: {msg}");
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn the_dataset_csv_reader_never_panics_and_names_the_file(
        edits in proptest::collection::vec(edit(), 1..4),
    ) {
        let base = read("reference/finger/prbs_seed1.csv");
        // A few hundred rows keep a case fast; the preamble and header come first.
        let base: String = base.lines().take(300).collect::<Vec<_>>().join("\n");
        let text = apply(&base, &edits);
        let opts = ReadOptions { ts: Some(0.01), ..ReadOptions::default() };
        if let Err(e) = parse_csv_str(&text, "edited.csv", &opts) {
            names_the_file(&e.to_string(), "edited.csv")?;
        }
    }

    #[test]
    fn a_valid_dataset_round_trips_through_its_csv_exactly(
        ts in 1e-4..1.0f64,
        u in proptest::collection::vec(-1e6..1e6f64, 2..60),
        warmup in 0..3usize,
    ) {
        let n = u.len();
        let y: Vec<f64> = u.iter().map(|v| 0.05 * v - 1e-3).collect();
        let mut d = Dataset::new(ts, u, y).unwrap();
        d.warmup = warmup.min(n - 1);
        let back = parse_csv_str(&to_csv_string(&d), "d.csv", &ReadOptions::default()).unwrap();
        prop_assert_eq!(back, d);
    }

    #[test]
    fn the_finger_toml_loader_never_panics_and_names_the_file(
        edits in proptest::collection::vec(edit(), 1..4),
    ) {
        let base = std::fs::read_to_string(common::root().join("assets/fingers/somo-finger.toml")).unwrap();
        let text = apply(&base, &edits);
        if let Err(e) = FingerDef::from_toml_str(&text, "edited.toml") {
            names_the_file(&e.to_string(), "edited.toml")?;
        }
    }

    #[test]
    fn the_model_json_loader_never_panics_and_names_the_file(
        edits in proptest::collection::vec(edit(), 1..4),
    ) {
        let base = read("reference/closedloop/armax2.json");
        let text = apply(&base, &edits);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("edited.json");
        std::fs::write(&path, text).unwrap();
        if let Err(e) = softpid::cli::tune::load_model(&path) {
            names_the_file(&e.to_string(), "edited.json")?;
        }
    }

    #[test]
    fn the_reference_csv_reader_never_panics_and_names_the_file(
        edits in proptest::collection::vec(edit(), 1..4),
    ) {
        let base = read("reference/finger/ramp.csv");
        let base: String = base.lines().take(200).collect::<Vec<_>>().join("\n");
        let text = apply(&base, &edits);
        if let Err(e) = Reference::parse_csv(&text, "edited.csv") {
            names_the_file(&e.to_string(), "edited.csv")?;
        }
    }
}
