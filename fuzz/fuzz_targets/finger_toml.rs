//! Fuzz target: the finger TOML loader (`FingerDef::from_toml_str`, what `--finger FILE`
//! reads) and the `--set KEY=VALUE` overrides (`FingerDef::set`) never panic; a refusal is one
//! line naming the file (`--set` for an override); a refused override changes nothing; an
//! accepted finger validates, builds its chain, and round-trips through `to_toml_string`.
//!
//! Input: the TOML text, then optionally a line `--set` and after it one override per line,
//! `KEY=VALUE` (split at the first `=` and trimmed, as the CLI does; a line without `=` is
//! skipped, the CLI refuses it before the finger sees it).
//! The checks are `oracles::finger_toml` (fuzz/oracles.rs), shared with tests/fuzz_regressions.rs.
#![no_main]

#[allow(dead_code)] // each target uses one oracle of the shared file
#[path = "../oracles.rs"]
mod oracles;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| oracles::finger_toml("fuzz-finger.toml", data));
