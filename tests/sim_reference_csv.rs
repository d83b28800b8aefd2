//! Reference-signal CSV files (`Reference::parse_csv`, `Reference::load_csv`): the `#` preamble
//! is read by hand and the rest by the csv crate, so quoted headers and values, a UTF-8
//! byte-order mark, CRLF line endings, blank and comment lines between the rows all read to the
//! same table; times and values are the file's exact floats; every error names the file, the
//! 1-based line as an editor shows it (preamble, blank and comment lines counted, CRLF or LF)
//! and the column when one value is at fault; and no input, however malformed, panics.
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use softpid::sim::{Reference, SimError};

fn table(text: &str) -> (Vec<f64>, Vec<f64>) {
    match Reference::parse_csv(text, "ref.csv").unwrap() {
        Reference::Table { t, r } => (t, r),
        other => panic!("not a table: {other:?}"),
    }
}

fn err(text: &str) -> String {
    Reference::parse_csv(text, "ref.csv")
        .unwrap_err()
        .to_string()
}

const PLAIN: &str = "# a reference\nt,r\n0,1.5\n0.5,2\n1,0.25\n";

#[test]
fn quoted_header_and_quoted_values_read_like_plain_ones() {
    let quoted = "# a reference\n\"t\",\"r\"\n\"0\",\"1.5\"\n\"0.5\", \"2\"\n \"1\" ,\"0.25\"\n";
    assert_eq!(table(quoted), table(PLAIN));
    assert_eq!(table(PLAIN), (vec![0.0, 0.5, 1.0], vec![1.5, 2.0, 0.25]));
}

#[test]
fn a_byte_order_mark_is_skipped_with_or_without_a_preamble() {
    assert_eq!(table(&format!("\u{feff}{PLAIN}")), table(PLAIN));
    assert_eq!(table("\u{feff}t,r\n0,1\n1,2\n"), table("t,r\n0,1\n1,2\n"));
    assert_eq!(
        table("\u{feff}0,1\n1,2\n"),
        (vec![0.0, 1.0], vec![1.0, 2.0])
    );
}

#[test]
fn crlf_line_endings_read_like_lf() {
    assert_eq!(table(&PLAIN.replace('\n', "\r\n")), table(PLAIN));
}

#[test]
fn blank_and_comment_lines_between_rows_are_skipped() {
    let text = "\n# head\n\nt,r\n0,1.5\n\n   \n# between\n   # indented\n0.5,2\n\n1,0.25\n\n";
    assert_eq!(table(text), table(PLAIN));
}

#[test]
fn values_are_the_exact_floats_of_the_file() {
    let text = "t,r\n0,0.1\n1e-300,-0.0\n0.30000000000000004,1.7976931348623157e308\n";
    let (t, r) = table(text);
    assert_eq!(t[1].to_bits(), 1e-300f64.to_bits());
    assert_eq!(t[2].to_bits(), (0.1f64 + 0.2).to_bits());
    assert_eq!(r[0].to_bits(), 0.1f64.to_bits());
    assert_eq!(r[1].to_bits(), (-0.0f64).to_bits());
    assert_eq!(r[2], f64::MAX);
}

#[test]
fn a_bad_value_names_the_line_and_the_column() {
    // Line 6 as an editor shows it: two preamble lines, the header, a blank and a comment line.
    let text = "# reference\n\nt,r\n0,1\n\n# note\n1,inf\n";
    assert_eq!(
        err(text),
        "ref.csv, line 7: column `r`: `inf` is not a finite number"
    );
    assert_eq!(
        err(&text.replace('\n', "\r\n")),
        "ref.csv, line 7: column `r`: `inf` is not a finite number"
    );
    assert_eq!(
        err("\u{feff}\"t\",\"r\"\r\n\"0\",\"1\"\r\n\"NaN\",\"2\"\r\n"),
        "ref.csv, line 3: column `t`: `NaN` is not a finite number"
    );
    assert_eq!(
        err("t,r\r\n0,1\r\n\r\n1,x\r\n"),
        "ref.csv, line 4: expected two numbers, found `1,x`"
    );
}

#[test]
fn malformed_rows_name_their_line() {
    assert_eq!(
        err("t,r\n0,1\n1,2,3\n"),
        "ref.csv, line 3: expected two columns `t,r`, found 3"
    );
    // A quoted comma is inside the field, not a separator.
    assert_eq!(
        err("t,r\n0,1\n\"1,5\",2\n"),
        "ref.csv, line 3: expected two numbers, found `\"1,5\",2`"
    );
    assert_eq!(
        err("t,r\n0,1\n1,\"2\n2,3\n"),
        "ref.csv, line 3: column `r`: a quoted value runs over several lines (a `\"` is not closed)"
    );
    assert_eq!(
        err("x,y\n0,1\n1,2\n"),
        "ref.csv, line 1: expected the header `t,r` or two numbers, found `x,y`"
    );
    assert_eq!(
        err("t,r\n0,1\nt,r\n1,2\n"),
        "ref.csv, line 3: expected two numbers, found `t,r`"
    );
    assert_eq!(
        err("# only\n\n"),
        "ref.csv, line 2: a reference file needs at least two data rows"
    );
    assert_eq!(
        err("t,r\n0,1\n0.5,3\n0.5,4\n"),
        "ref.csv, line 4: times must increase strictly: 0.5 after 0.5"
    );
}

#[test]
fn load_csv_reads_a_bom_crlf_file_and_names_unreadable_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.csv");
    std::fs::write(&path, format!("\u{feff}{}", PLAIN.replace('\n', "\r\n"))).unwrap();
    assert_eq!(
        Reference::load_csv(&path).unwrap(),
        Reference::parse_csv(PLAIN, "x").unwrap()
    );

    std::fs::write(&path, b"t,r\n0,1\n1,\xff\n").unwrap();
    let shown = path.display().to_string();
    assert_eq!(
        Reference::load_csv(&path).unwrap_err().to_string(),
        format!("{shown}, line 0: not a UTF-8 text file (invalid byte at offset 10)")
    );

    let missing = dir.path().join("missing.csv");
    let e = Reference::load_csv(&missing).unwrap_err();
    let SimError::Csv { file, line, msg } = &e else {
        panic!("not a CSV error: {e}");
    };
    assert_eq!((file.as_str(), *line), (missing.to_str().unwrap(), 0));
    assert!(msg.starts_with("cannot read the file"), "{e}");
}

#[test]
fn old_mac_cr_line_endings_read_like_lf_and_count_as_lines() {
    assert_eq!(table(&PLAIN.replace('\n', "\r")), table(PLAIN));
    assert_eq!(
        err("# c\rt,r\r0,1\r\r# note\r1,x\r"),
        "ref.csv, line 6: expected two numbers, found `1,x`"
    );
}

fn csvish() -> impl Strategy<Value = String> {
    proptest::collection::vec(
        prop_oneof![
            Just("0".to_string()),
            Just("1.5".to_string()),
            Just("t".to_string()),
            Just("r".to_string()),
            Just(",".to_string()),
            Just("\"".to_string()),
            Just("#".to_string()),
            Just(" ".to_string()),
            Just("\n".to_string()),
            Just("\r".to_string()),
            Just("\u{feff}".to_string()),
            Just("é".to_string()),
            Just("inf".to_string()),
            any::<char>().prop_map(String::from),
        ],
        0..60,
    )
    .prop_map(|v| v.concat())
}

fn finite_f64() -> impl Strategy<Value = f64> {
    any::<u64>()
        .prop_map(f64::from_bits)
        .prop_filter("finite", |v| v.is_finite())
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn no_input_panics(text in csvish()) {
        let _ = Reference::parse_csv(&text, "ref.csv");
    }

    #[test]
    fn written_floats_read_back_bit_for_bit(
        steps in proptest::collection::vec(1e-6..10.0f64, 1..30),
        values in proptest::collection::vec(finite_f64(), 30),
        crlf in any::<bool>(),
        quoted in any::<bool>(),
    ) {
        let mut t = vec![0.0];
        for s in &steps {
            let last = t[t.len() - 1];
            t.push(last + s);
        }
        let r: Vec<f64> = values[..t.len()].to_vec();
        let end = if crlf { "\r\n" } else { "\n" };
        let q = if quoted { "\"" } else { "" };
        let mut text = format!("# written{end}{q}t{q},{q}r{q}{end}");
        for (a, b) in t.iter().zip(&r) {
            text.push_str(&format!("{q}{a}{q},{q}{b:e}{q}{end}"));
        }
        let (t2, r2) = table(&text);
        prop_assert_eq!(bits(&t2), bits(&t));
        prop_assert_eq!(bits(&r2), bits(&r));
    }
}

#[test]
fn too_few_rows_is_reported_at_the_last_line_whatever_the_line_ends() {
    for end in ["\n", "\r\n", "\r"] {
        let text = ["# one row only", "t,r", "0,1", ""].join(end);
        assert_eq!(
            err(&text),
            "ref.csv, line 3: a reference file needs at least two data rows",
            "{end:?}"
        );
    }
}
