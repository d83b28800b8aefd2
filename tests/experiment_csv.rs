//! Dataset CSV I/O: the reference files, every error with its line, `--held-before`, and an
//! exact round trip (property test).
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use softpid::experiment::{
    Channel, Dataset, DatasetError, DatasetMeta, ReadOptions, parse_csv_str, read_csv,
    to_csv_string, write_csv,
};

/// The reference data copied into the repository (`tests/data/reference`, provenance in its
/// README).
fn reference_dir() -> PathBuf {
    common::data("reference")
}

fn held_before() -> ReadOptions {
    ReadOptions {
        held_before: true,
        ..ReadOptions::default()
    }
}

fn err_text(text: &str) -> String {
    parse_csv_str(text, "f.csv", &ReadOptions::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn reads_prbs_seed1_with_held_before_shift() {
    let dir = reference_dir();
    let path = dir.join("finger/prbs_seed1.csv");
    let raw = read_csv(&path, &ReadOptions::default()).unwrap();
    assert_eq!(raw.len(), 1051);
    assert!((raw.ts - 0.01).abs() < 1e-12);
    assert!(raw.channels.is_empty());
    // The file's row 251 (t = 2.51) holds the first PRBS level, held during (2.50, 2.51].
    assert_eq!(raw.u[250], 27.5);
    assert_eq!(raw.u[251], 25.0);

    let opts = ReadOptions {
        held_before: true,
        warmup_s: Some(2.5),
        ..ReadOptions::default()
    };
    let d = read_csv(&path, &opts).unwrap();
    assert_eq!(d.len(), 1050, "held-before drops the last row");
    assert_eq!(d.u[249], 27.5);
    assert_eq!(d.u[250], 25.0, "the level applied from t = 2.50 s");
    assert_eq!(d.t[250], 2.5);
    assert_eq!(d.y[..], raw.y[..1050]);
    assert_eq!(d.u[..], raw.u[1..]);
    assert_eq!(d.warmup, 250);
    assert_eq!(d.meta.source, path.display().to_string());
}

#[test]
fn reads_joint_angles_as_channels() {
    let dir = reference_dir();
    let d = read_csv(&dir.join("finger/prbs_seed1_q.csv"), &held_before()).unwrap();
    assert_eq!(d.len(), 1050);
    let names: Vec<&str> = d.channels.iter().map(|c| c.name.as_str()).collect();
    let expected: Vec<String> = (1..=10).map(|i| format!("q{i}")).collect();
    assert_eq!(names, expected);
    assert_eq!(d.channel("q1").unwrap()[1], -0.168280542349);
}

#[test]
fn reads_every_reference_time_series() {
    let dir = reference_dir();
    for (rel, rows) in [
        ("finger/prbs_seed1.csv", 1051),
        ("finger/prbs_seed1_q.csv", 1051),
        ("finger/ramp.csv", 8201),
        ("finger/step_response.csv", 201),
        ("ident/armax_truth_seed1.csv", 1050),
        ("ident/armax_truth_seed2.csv", 1050),
    ] {
        let d = read_csv(&dir.join(rel), &ReadOptions::default()).unwrap();
        assert_eq!(d.len(), rows, "{rel}");
        assert!((d.ts - 0.01).abs() < 1e-12, "{rel}");
        let h = read_csv(&dir.join(rel), &held_before()).unwrap();
        assert_eq!(h.len(), rows - 1, "{rel}");
    }
}

#[test]
fn static_map_and_table_files_are_rejected_with_a_clear_error() {
    let dir = reference_dir();
    let e = read_csv(&dir.join("finger/steps.csv"), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("steps.csv:1:"), "{e}");
    assert!(e.contains("no `t` or `y` column"), "{e}");
    assert!(e.contains("static map"), "{e}");
    let e = read_csv(&dir.join("ident/crb.csv"), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("crb.csv:1:") && e.contains("no `t`, `u` or `y` column"),
        "{e}"
    );
}

#[test]
fn columns_are_found_by_name_in_any_order() {
    let d = parse_csv_str(
        "q1, Y ,\"u\",T\n1,0.5,27.5,0\n2,0.6,25,0.01\n3,0.7,30,0.02\n",
        "f.csv",
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(d.t, vec![0.0, 0.01, 0.02]);
    assert_eq!(d.u, vec![27.5, 25.0, 30.0]);
    assert_eq!(d.y, vec![0.5, 0.6, 0.7]);
    assert_eq!(
        d.channels,
        vec![Channel {
            name: "q1".into(),
            values: vec![1.0, 2.0, 3.0]
        }]
    );
}

#[test]
fn errors_name_the_file_and_line() {
    assert_eq!(
        err_text("t,u,y\n0,1,2\n0.01,abc,2\n"),
        "f.csv:3: column `u`: `abc` is not a number"
    );
    assert_eq!(
        err_text("t,u,y\n0,1,2\n0.01,NaN,2\n"),
        "f.csv:3: column `u`: `NaN` is not a finite number"
    );
    assert_eq!(
        err_text("t,u,y\n0,1,2\n0.01,1,inf\n"),
        "f.csv:3: column `y`: `inf` is not a finite number"
    );
    assert_eq!(
        err_text("t,u,y\n0,1,2\n0.01,,2\n"),
        "f.csv:3: column `u`: empty value"
    );
    assert_eq!(
        err_text("t,u,y\n0,1,2\n0.01,1\n"),
        "f.csv:3: 2 fields, but the header names 3 columns"
    );
    assert_eq!(
        err_text("# c\nt,u,y\n0,1,2\n0.01,1,2\n0.01,1,2\n"),
        "f.csv:5: time does not increase: t = 0.01 after t = 0.01 on line 4"
    );
    let e = err_text("t,u,y\n0,1,2\n0.01,1,2\n0.03,1,2\n0.04,1,2\n");
    assert!(
        e.starts_with("f.csv:4: time is not uniformly sampled: step 0.02 s from the previous row, expected 0.01 s"),
        "{e}"
    );
    assert!(err_text("t,u\n0,1\n0.01,1\n").starts_with("f.csv:1: the header has no `y` column"));
    assert_eq!(
        err_text(""),
        "f.csv: the file is empty: expected a header line `t,u,y` and data rows"
    );
    assert_eq!(err_text("\n# only a comment\n\n"), err_text(""));
    assert_eq!(
        err_text("t,u,y\n"),
        "f.csv: the file has a header but no data rows"
    );
    assert!(err_text("t,u,y\n0,1,2\n").contains("at least 2"));
    assert_eq!(
        err_text("t,u,u\n0,1,2\n"),
        "f.csv:1: column `u` appears twice in the header"
    );
    assert!(err_text("t;u;y\n0;1;2\n").contains("comma-separated"));
    assert!(
        err_text("# warmup_rows = 5\nt,u,y\n0,1,2\n0.01,1,2\n").starts_with("f.csv:1: the warm-up")
    );
}

#[test]
fn read_csv_names_a_missing_file() {
    let e = read_csv(Path::new("/nonexistent/x.csv"), &ReadOptions::default()).unwrap_err();
    assert!(matches!(&e, DatasetError::File { file, .. } if file == "/nonexistent/x.csv"));
    assert!(
        e.to_string()
            .starts_with("/nonexistent/x.csv: cannot read the file")
    );
}

#[test]
fn file_without_time_column_needs_the_sample_time() {
    let text = "u,y\n1,2\n3,4\n5,6\n";
    let e = err_text(text);
    assert!(
        e.contains("no `t` column") && e.contains("sample time"),
        "{e}"
    );
    let opts = ReadOptions {
        ts: Some(0.02),
        ..ReadOptions::default()
    };
    let d = parse_csv_str(text, "f.csv", &opts).unwrap();
    assert_eq!(d.t, vec![0.0, 0.02, 0.04]);
    assert_eq!(d.ts, 0.02);
}

#[test]
fn given_sample_time_must_agree_with_the_time_column() {
    let opts = ReadOptions {
        ts: Some(0.02),
        ..ReadOptions::default()
    };
    let e = parse_csv_str("t,u,y\n0,1,2\n0.01,1,2\n", "f.csv", &opts).unwrap_err();
    assert!(e.to_string().contains("ts = 0.02 s was given"), "{e}");
}

#[test]
fn warmup_seconds_mark_leading_rows() {
    let text = "t,u,y\n0,1,0\n0.01,1,0\n0.02,1,0\n0.03,2,0\n0.04,1,0\n";
    let opts = ReadOptions {
        warmup_s: Some(0.03),
        ..ReadOptions::default()
    };
    assert_eq!(parse_csv_str(text, "f.csv", &opts).unwrap().warmup, 3);
}

fn sample_dataset() -> Dataset {
    let mut d = Dataset::new(
        0.01,
        vec![27.5, 25.0, 30.0, 30.0],
        vec![0.0, 0.1, -1e-300, 1.0 / 3.0],
    )
    .unwrap();
    d.channels.push(Channel {
        name: "q1".into(),
        values: vec![-0.0, 1e22, f64::MIN_POSITIVE, -123.456],
    });
    d.warmup = 1;
    d.meta = DatasetMeta {
        source: "experiment".into(),
        finger: Some("somo-finger".into()),
        seed: Some(7),
        design: Some("random binary 25/30, hold 0.1 s".into()),
        plant: Some("test plant (softpid plant --model m.json)".into()),
        input_range: None,
        partial: Some("plant `p` at sample 4: no reply within 5 s".into()),
    };
    d
}

#[test]
fn write_then_read_gives_an_identical_dataset() {
    let d = sample_dataset();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.csv");
    write_csv(&d, &path).unwrap();
    let back = read_csv(&path, &ReadOptions::default()).unwrap();
    assert_eq!(back, d);
    assert_eq!(back.channels[0].values[0].to_bits(), (-0.0f64).to_bits());
    // No temporary file is left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn write_csv_refuses_an_invalid_dataset_and_keeps_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.csv");
    std::fs::write(&path, "old").unwrap();
    let mut d = sample_dataset();
    d.u[1] = f64::NAN;
    assert!(write_csv(&d, &path).is_err());
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
}

fn finite_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<u64>()
            .prop_map(f64::from_bits)
            .prop_filter("finite", |v| v.is_finite()),
        -100.0..100.0f64,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn csv_round_trip_is_exact(
        n in 2usize..40,
        ts in prop_oneof![Just(0.01), 1e-4..1.0f64],
        seed in any::<u64>(),
        vals in proptest::collection::vec(finite_f64(), 120),
        n_ch in 0usize..3,
        warmup in 0usize..2,
    ) {
        let pick = |i: usize| vals[(i + seed as usize % 7) % vals.len()];
        let u: Vec<f64> = (0..n).map(pick).collect();
        let y: Vec<f64> = (0..n).map(|k| pick(k + 40)).collect();
        let mut d = Dataset::new(ts, u, y).unwrap();
        for c in 0..n_ch {
            d.channels.push(Channel { name: format!("q{}", c + 1), values: (0..n).map(|k| pick(k + 80 + c)).collect() });
        }
        d.warmup = warmup;
        d.meta.seed = Some(seed);
        let text = to_csv_string(&d);
        let back = parse_csv_str(&text, "mem.csv", &ReadOptions::default()).unwrap();
        prop_assert_eq!(back.ts.to_bits(), d.ts.to_bits());
        for (a, b) in back.t.iter().chain(&back.u).chain(&back.y).zip(d.t.iter().chain(&d.u).chain(&d.y)) {
            prop_assert_eq!(a.to_bits(), b.to_bits());
        }
        for (ca, cb) in back.channels.iter().zip(&d.channels) {
            for (a, b) in ca.values.iter().zip(&cb.values) {
                prop_assert_eq!(a.to_bits(), b.to_bits());
            }
        }
        prop_assert_eq!(back, d);
    }
}

// The CSV layer (the `#` preamble by hand, the rest by the csv crate): quoting, BOM, CRLF, blank
// and comment lines, with the same line numbers and exact floats.

fn csv_layer_err(text: &str) -> String {
    parse_csv_str(text, "f.csv", &ReadOptions::default())
        .unwrap_err()
        .to_string()
}

const PLAIN_DATASET: &str = "# softpid dataset\n# ts = 0.01\n# warmup_rows = 1\nt,u,y,q1\n0,27.5,0,-0.5\n0.01,25,0.1,1e-300\n0.02,30,0.2,0.3\n";

#[test]
fn quoted_header_and_quoted_values_read_like_plain_ones() {
    let plain = parse_csv_str(PLAIN_DATASET, "f.csv", &ReadOptions::default()).unwrap();
    let quoted = "# softpid dataset\n# ts = 0.01\n# warmup_rows = 1\n\"t\",\"u\",\"y\",\"q1\"\n\"0\",\"27.5\",\"0\",\"-0.5\"\n\"0.01\", \"25\" ,\"0.1\",\"1e-300\"\n0.02,\"30\",0.2,\"0.3\"\n";
    let d = parse_csv_str(quoted, "f.csv", &ReadOptions::default()).unwrap();
    assert_eq!(d, plain);
    assert_eq!(d.warmup, 1);
    assert_eq!(d.channel("q1").unwrap()[1].to_bits(), 1e-300f64.to_bits());
    // A quoted comma is part of the field, not a separator.
    assert_eq!(
        csv_layer_err("t,u,y\n0,1,2\n0.01,\"1,5\",2\n"),
        "f.csv:3: column `u`: `1,5` is not a number"
    );
}

#[test]
fn a_byte_order_mark_is_skipped_and_the_preamble_still_read() {
    let plain = parse_csv_str(PLAIN_DATASET, "f.csv", &ReadOptions::default()).unwrap();
    let with_bom = format!("\u{feff}{PLAIN_DATASET}");
    assert_eq!(
        parse_csv_str(&with_bom, "f.csv", &ReadOptions::default()).unwrap(),
        plain
    );
    let d = parse_csv_str(
        "\u{feff}t,u,y\n0,1,2\n0.01,1,2\n",
        "f.csv",
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(d.u, vec![1.0, 1.0]);
    assert_eq!(
        csv_layer_err("\u{feff}# ts = 0.01\nt,u,y\n0,1,2\n0.01,1,x\n"),
        "f.csv:4: column `y`: `x` is not a number"
    );

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bom.csv");
    std::fs::write(&path, &with_bom).unwrap();
    let back = read_csv(&path, &ReadOptions::default()).unwrap();
    assert_eq!(back.u, plain.u);
    assert_eq!(back.meta.source, path.display().to_string());
}

#[test]
fn crlf_line_endings_read_like_lf_and_keep_the_line_numbers() {
    let plain = parse_csv_str(PLAIN_DATASET, "f.csv", &ReadOptions::default()).unwrap();
    let crlf = PLAIN_DATASET.replace('\n', "\r\n");
    assert_eq!(
        parse_csv_str(&crlf, "f.csv", &ReadOptions::default()).unwrap(),
        plain
    );
    let text = "# c\r\nt,u,y\r\n0,1,2\r\n0.01,1,2\r\n0.02,abc,2\r\n";
    assert_eq!(
        csv_layer_err(text),
        "f.csv:5: column `u`: `abc` is not a number"
    );
    assert_eq!(
        csv_layer_err("t,u,y\r\n0,1,2\r\n0.01,1,2\r\n0.01,1,2\r\n"),
        "f.csv:4: time does not increase: t = 0.01 after t = 0.01 on line 3"
    );
}

#[test]
fn blank_and_comment_lines_between_rows_count_in_the_line_numbers() {
    let text =
        "\n# ts = 0.01\n\nt,u,y\n0,1,2\n\n   \n# a note\n  # indented\n0.01,1,2\n\n0.02,1,\"\"\n";
    assert_eq!(csv_layer_err(text), "f.csv:12: column `y`: empty value");
    let ok = text.replace(",\"\"", ",3");
    let d = parse_csv_str(&ok, "f.csv", &ReadOptions::default()).unwrap();
    assert_eq!(d.y, vec![2.0, 2.0, 3.0]);
    assert_eq!(d.t, vec![0.0, 0.01, 0.02]);
}

#[test]
fn malformed_quoting_and_headers_name_the_line_and_column() {
    assert_eq!(
        csv_layer_err("t,u,y\n0,1,2\n0.01,\"1,2\n0.02,1,2\n"),
        "f.csv:3: column `u`: a quoted value runs over several lines (a `\"` is not closed)"
    );
    assert_eq!(
        csv_layer_err("# c\n\"t\",\"u,y\n0,1,2\n"),
        "f.csv:2: header column 2: a quoted name runs over several lines (a `\"` is not closed)"
    );
    assert_eq!(
        csv_layer_err("\"t;u;y\"\n0;1;2\n"),
        "f.csv:1: the header has a single column; the file must be comma-separated"
    );
    assert_eq!(
        csv_layer_err("t,\"\",y\n0,1,2\n"),
        "f.csv:1: header column 2 has no name"
    );
    assert_eq!(
        csv_layer_err("t,u,y\n0,1,2\n0.01,1,2,\n"),
        "f.csv:3: 4 fields, but the header names 3 columns"
    );
}

#[test]
fn write_then_read_with_crlf_and_bom_is_still_exact() {
    let d = sample_dataset();
    let text = format!("\u{feff}{}", to_csv_string(&d).replace('\n', "\r\n"));
    let back = parse_csv_str(&text, "mem.csv", &ReadOptions::default()).unwrap();
    assert_eq!(back, d);
    assert_eq!(back.channels[0].values[0].to_bits(), (-0.0f64).to_bits());
}

fn csvish_text() -> impl Strategy<Value = String> {
    proptest::collection::vec(
        prop_oneof![
            Just("0".to_string()),
            Just("0.01".to_string()),
            Just("t".to_string()),
            Just("u".to_string()),
            Just("y".to_string()),
            Just("# ts = 0.01".to_string()),
            Just(",".to_string()),
            Just("\"".to_string()),
            Just(" ".to_string()),
            Just("\n".to_string()),
            Just("\r".to_string()),
            Just("\u{feff}".to_string()),
            Just("é".to_string()),
            any::<char>().prop_map(String::from),
        ],
        0..80,
    )
    .prop_map(|v| v.concat())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn no_input_panics(text in csvish_text(), held in any::<bool>()) {
        let opts = ReadOptions { held_before: held, ..ReadOptions::default() };
        let _ = parse_csv_str(&text, "f.csv", &opts);
    }
}

#[test]
fn old_mac_cr_line_endings_read_like_lf_and_count_as_lines() {
    let plain = parse_csv_str(PLAIN_DATASET, "f.csv", &ReadOptions::default()).unwrap();
    let cr = PLAIN_DATASET.replace('\n', "\r");
    assert_eq!(
        parse_csv_str(&cr, "f.csv", &ReadOptions::default()).unwrap(),
        plain
    );
    assert_eq!(
        csv_layer_err("# ts = 0.01\rt,u,y\r0,1,2\r# note\r0.01,1,x\r"),
        "f.csv:5: column `y`: `x` is not a number"
    );
}
