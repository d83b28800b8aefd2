//! Fuzz target: the reference-signal CSV reader (`softpid::sim::Reference::parse_csv`, what
//! `softpid simulate --reference FILE` reads) never panics; a refusal is one line naming the
//! file; an accepted table validates and samples (at a coarse step, so a case stays cheap)
//! without a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use softpid::sim::Reference;

const NAME: &str = "fuzz-reference.csv";

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Reference::parse_csv(text, NAME) {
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
        Ok(r) => {
            if let Err(e) = r.validate() {
                panic!("an accepted reference does not validate: {e}");
            }
            let d = r.duration();
            assert!(d.is_finite() && d > 0.0, "duration {d}");
            // About 64 samples whatever the duration.
            for k in 0..=64 {
                let _ = r.value(d * f64::from(k) / 64.0);
            }
            let _ = r.flip_times();
        }
    }
});
