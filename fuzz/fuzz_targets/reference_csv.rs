//! Fuzz target: the reference-signal CSV reader (`softpid::sim::Reference::parse_csv`, what
//! `softpid simulate --reference FILE` reads) never panics; a refusal is one line naming the
//! file; an accepted table validates and samples (at a coarse step, so a case stays cheap)
//! without a panic.
//! The checks are `oracles::reference_csv` (fuzz/oracles.rs), shared with tests/fuzz_regressions.rs.
#![no_main]

#[allow(dead_code)] // each target uses one oracle of the shared file
#[path = "../oracles.rs"]
mod oracles;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| oracles::reference_csv("fuzz-reference.csv", data));
