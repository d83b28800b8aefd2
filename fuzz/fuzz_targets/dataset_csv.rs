//! Fuzz target: the dataset CSV reader (`softpid::experiment::parse_csv_str`, what
//! `softpid identify --data` and the Experiment step's import read) never panics; a refusal is
//! one line naming the file; an accepted file written back with `to_csv_string` reads back to
//! the same dataset, and writing that gives the same text.
//!
//! Input: the file's text. An optional first byte 0x01–0x07 picks the read options, as the
//! flags would: bit 0 `--held-before`, bit 1 `--ts 0.01`, bit 2 `--warmup 0.05`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use softpid::experiment::{ReadOptions, parse_csv_str, to_csv_string};

const NAME: &str = "fuzz-dataset.csv";

fuzz_target!(|data: &[u8]| {
    let (opts, data) = match data.split_first() {
        Some((&b, rest)) if (1..8).contains(&b) => (
            ReadOptions {
                held_before: b & 1 != 0,
                ts: (b & 2 != 0).then_some(0.01),
                warmup_s: (b & 4 != 0).then_some(0.05),
            },
            rest,
        ),
        _ => (ReadOptions::default(), data),
    };
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_csv_str(text, NAME, &opts) {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                !msg.contains('\n'),
                "a refusal of more than one line: {msg:?}"
            );
            assert!(
                msg.contains(NAME),
                "a refusal that does not name the file: {msg:?}"
            );
        }
        Ok(d) => {
            let written = to_csv_string(&d);
            let back = match parse_csv_str(&written, "written.csv", &ReadOptions::default()) {
                Ok(b) => b,
                Err(e) => panic!(
                    "a dataset read from a file does not read back once written: {e}\n{written}"
                ),
            };
            assert_eq!(
                back, d,
                "the dataset changed on a write and read\n{written}"
            );
            assert_eq!(to_csv_string(&back), written, "a second write differs");
        }
    }
});
