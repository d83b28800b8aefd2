//! Fuzz target: the model file reader (`softpid::cli::tune::model_from_json_str`, what
//! `softpid tune --model` and `simulate --model` read) never panics; a refusal is one line
//! naming the file; an accepted model builds its transfer function (as `tune` does next)
//! without a panic, and round-trips through the JSON `identify` writes.
//! The checks are `oracles::model_json` (fuzz/oracles.rs), shared with tests/fuzz_regressions.rs.
#![no_main]

#[allow(dead_code)] // each target uses one oracle of the shared file
#[path = "../oracles.rs"]
mod oracles;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| oracles::model_json("fuzz-model.json", data));
