//! Fuzz target: the session loader never panics, whatever the bytes; a refusal is one line
//! naming the file; whatever it accepts saves and loads back to an equal session with a
//! byte-identical second save.
//! The checks are `oracles::session_load` (fuzz/oracles.rs), shared with tests/fuzz_regressions.rs.
#![no_main]

#[allow(dead_code)] // each target uses one oracle of the shared file
#[path = "../oracles.rs"]
mod oracles;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| oracles::session_load("fuzz.json", data));
