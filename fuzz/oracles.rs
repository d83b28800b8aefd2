//! The fuzz oracles: what each file reader must do with any input, the one implementation
//! shared by the cargo-fuzz targets (`fuzz/fuzz_targets/*.rs`, `#[path]`-included) and by
//! their regression test in `cargo test` (`tests/fuzz_regressions.rs`). Each function takes the
//! name the reader is given and the raw bytes, and panics when the reader breaks its contract:
//! it panicked, a refusal is not one line naming the file, or accepted input does not
//! round-trip through the format's writer. Input that is not UTF-8 is not a text file: skipped.

use std::sync::OnceLock;

use softpid::experiment::{ReadOptions, parse_csv_str, to_csv_string};
use softpid::plant::FingerDef;
use softpid::plant::chain::Chain;
use softpid::session::Session;
use softpid::sim::Reference;

/// A refusal is one line naming `name`.
pub fn one_line_naming(msg: &str, name: &str) {
    assert!(
        !msg.contains('\n'),
        "a refusal of more than one line: {msg:?}"
    );
    assert!(
        msg.contains(name),
        "a refusal that does not name {name}: {msg:?}"
    );
}

/// The dataset CSV reader (`parse_csv_str`, what `softpid identify` and Import CSV read). An
/// optional first byte 0x01–0x07 picks the read options, as the flags would: bit 0
/// `--held-before`, bit 1 `--ts 0.01`, bit 2 `--warmup 0.05`. Accepted: written back with
/// `to_csv_string` it reads back equal, and a second write gives the same text.
pub fn dataset_csv(name: &str, data: &[u8]) {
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
    match parse_csv_str(text, name, &opts) {
        Err(e) => one_line_naming(&e.to_string(), name),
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
}

/// An accepted finger (after loading, after each accepted override): valid, and its chain
/// builds (cheap; `Finger::new` would compute the modes, too slow per execution).
fn finger_accepted(def: &FingerDef) {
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

/// The finger TOML loader (`FingerDef::from_toml_str`, `--finger FILE`) and the `--set`
/// overrides (`FingerDef::set`). Input: the TOML, then optionally a line `--set` and one
/// `KEY=VALUE` per line after it (split at the first `=` and trimmed, as the CLI does; a line
/// without `=` is skipped, the CLI refuses it before the finger sees it; at most 16). A refused
/// override is one line naming `--set` and changes nothing; the final finger round-trips
/// through `to_toml_string` (once: the parse is most of an execution's time).
pub fn finger_toml(name: &str, data: &[u8]) {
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
    let mut def = match FingerDef::from_toml_str(toml, name) {
        Ok(d) => d,
        Err(e) => {
            one_line_naming(&e.to_string(), name);
            if sets.is_empty() {
                return;
            }
            // Overrides still get exercised, on the built-in finger (parsed once).
            static BUILT_IN: OnceLock<FingerDef> = OnceLock::new();
            BUILT_IN.get_or_init(FingerDef::default_finger).clone()
        }
    };
    finger_accepted(&def);
    for line in sets.lines().take(16) {
        let Some((k, v)) = line.split_once('=') else {
            continue;
        };
        let before = def.clone();
        match def.set(k.trim(), v.trim()) {
            Ok(()) => finger_accepted(&def),
            Err(e) => {
                one_line_naming(&e.to_string(), "--set");
                assert_eq!(def, before, "a refused override changed the finger");
            }
        }
    }
    let written = match def.to_toml_string() {
        Ok(t) => t,
        Err(e) => panic!("an accepted finger does not serialise: {e}"),
    };
    match FingerDef::from_toml_str(&written, "written.toml") {
        Ok(back) => assert_eq!(
            back, def,
            "the finger changed on a write and read\n{written}"
        ),
        Err(e) => panic!("a written finger does not load: {e}\n{written}"),
    }
}

/// The model JSON reader (`softpid::cli::tune::model_from_json_str`, `--model FILE`). Accepted:
/// its transfer function builds without a panic, and it round-trips through JSON.
pub fn model_json(name: &str, data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match softpid::cli::tune::model_from_json_str(text, name) {
        Err(e) => one_line_naming(&e.to_string(), name),
        Ok(m) => {
            let _ = softpid::control::Tf::from_model(&m);
            let written = match serde_json::to_string_pretty(&m) {
                Ok(w) => w,
                Err(e) => panic!("an accepted model does not serialise: {e}"),
            };
            match softpid::cli::tune::model_from_json_str(&written, "written.json") {
                Ok(back) => assert_eq!(back, m, "the model changed on a write and read\n{written}"),
                Err(e) => panic!("a written model does not load: {e}\n{written}"),
            }
        }
    }
}

/// The reference CSV reader (`Reference::parse_csv`, `simulate --reference FILE`). Accepted:
/// it validates, has a finite positive duration, and evaluates at about 64 instants.
pub fn reference_csv(name: &str, data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Reference::parse_csv(text, name) {
        Err(e) => one_line_naming(&e.to_string(), name),
        Ok(r) => {
            if let Err(e) = r.validate() {
                panic!("an accepted reference does not validate: {e}");
            }
            let d = r.duration();
            assert!(d.is_finite() && d > 0.0, "duration {d}");
            for k in 0..=64 {
                let _ = r.value(d * f64::from(k) / 64.0);
            }
            let _ = r.flip_times();
        }
    }
}

/// The session loader (`Session::from_json_str`). Accepted: it saves and loads back to an
/// equal session without warnings, and a second save is byte-identical.
pub fn session_load(name: &str, data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Session::from_json_str(text, name) {
        Err(e) => one_line_naming(&e.to_string(), name),
        Ok((s, _warnings)) => {
            let saved = match s.to_json_string() {
                Ok(t) => t,
                Err(e) => panic!("a loaded session failed to serialise: {e}"),
            };
            let (back, w) = match Session::from_json_str(&saved, "resaved.json") {
                Ok(x) => x,
                Err(e) => panic!("a saved session does not load: {e}"),
            };
            assert!(w.is_empty(), "warnings on a saved session: {w:?}");
            assert_eq!(back, s);
            assert_eq!(back.to_json_string().ok().as_deref(), Some(saved.as_str()));
        }
    }
}
