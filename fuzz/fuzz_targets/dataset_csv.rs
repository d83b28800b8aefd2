//! Fuzz target: the dataset CSV reader (`softpid::experiment::parse_csv_str`, what
//! `softpid identify --data` and the Experiment step's import read) never panics; a refusal is
//! one line naming the file; an accepted file written back with `to_csv_string` reads back to
//! the same dataset, and writing that gives the same text.
//!
//! Input: the file's text. An optional first byte 0x01–0x07 picks the read options, as the
//! flags would: bit 0 `--held-before`, bit 1 `--ts 0.01`, bit 2 `--warmup 0.05`.
//! The checks are `oracles::dataset_csv` (fuzz/oracles.rs), shared with tests/fuzz_regressions.rs.
#![no_main]

#[allow(dead_code)] // each target uses one oracle of the shared file
#[path = "../oracles.rs"]
mod oracles;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| oracles::dataset_csv("fuzz-dataset.csv", data));
