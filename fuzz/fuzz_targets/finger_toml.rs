//! Fuzz target: the finger TOML loader (`FingerDef::from_toml_str`, what `--finger FILE`
//! reads) and the `--set KEY=VALUE` overrides (`FingerDef::set`) never panic; a refusal is one
//! line naming the file (`--set` for an override); a refused override changes nothing; an
//! accepted finger validates, builds its chain, and round-trips through `to_toml_string`.
//!
//! Input: the TOML text, then optionally a line `--set` and after it one override per line,
//! `KEY=VALUE` (split at the first `=` and trimmed, as the CLI does; a line without `=` is
//! skipped, the CLI refuses it before the finger sees it).
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use softpid::plant::FingerDef;
use softpid::plant::chain::Chain;

const NAME: &str = "fuzz-finger.toml";

fn one_line_naming(msg: &str, name: &str) {
    assert!(
        !msg.contains('\n'),
        "a refusal of more than one line: {msg:?}"
    );
    assert!(
        msg.contains(name),
        "a refusal that does not name {name}: {msg:?}"
    );
}

/// An accepted finger (after loading, after each accepted override): valid, and its chain
/// builds (cheap; `Finger::new` would compute the modes, too slow per execution).
fn check_accepted(def: &FingerDef) {
    if let Err(e) = def.validate("accepted") {
        panic!("an accepted finger does not validate: {e}");
    }
    let chain = match Chain::new(def) {
        Ok(c) => c,
        Err(e) => panic!("an accepted finger does not build its chain: {e}"),
    };
    let q = vec![0.0; chain.n];
    let _ = (chain.delta_r(&q), chain.tip_position(&q));
}

/// The final finger round-trips through its TOML (once per execution: the parse is most of
/// an execution's time).
fn check_round_trip(def: &FingerDef) {
    let text = match def.to_toml_string() {
        Ok(t) => t,
        Err(e) => panic!("an accepted finger does not serialise: {e}"),
    };
    match FingerDef::from_toml_str(&text, "written.toml") {
        Ok(back) => assert_eq!(&back, def, "the finger changed on a write and read\n{text}"),
        Err(e) => panic!("a written finger does not load: {e}\n{text}"),
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (toml, sets) = match text.split_once("\n--set\n") {
        Some((t, s)) => (t, s),
        None => match text.strip_prefix("--set\n") {
            Some(s) => ("", s),
            None => (text, ""),
        },
    };
    let mut def = match FingerDef::from_toml_str(toml, NAME) {
        Ok(d) => d,
        Err(e) => {
            one_line_naming(&e.to_string(), NAME);
            if sets.is_empty() {
                return;
            }
            // Overrides still get exercised, on the built-in finger (parsed once).
            static BUILT_IN: OnceLock<FingerDef> = OnceLock::new();
            BUILT_IN.get_or_init(FingerDef::default_finger).clone()
        }
    };
    check_accepted(&def);
    for line in sets.lines().take(16) {
        let Some((k, v)) = line.split_once('=') else {
            continue;
        };
        let before = def.clone();
        match def.set(k.trim(), v.trim()) {
            Ok(()) => check_accepted(&def),
            Err(e) => {
                one_line_naming(&e.to_string(), "--set");
                assert_eq!(def, before, "a refused override changed the finger");
            }
        }
    }
    check_round_trip(&def);
});
