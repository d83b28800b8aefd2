//! Fuzz target: the model file reader (`softpid::cli::tune::model_from_json_str`, what
//! `softpid tune --model` and `simulate --model` read) never panics; a refusal is one line
//! naming the file; an accepted model builds its transfer function (as `tune` does next)
//! without a panic, and round-trips through the JSON `identify` writes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use softpid::cli::tune::model_from_json_str;
use softpid::control::Tf;

const NAME: &str = "fuzz-model.json";

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match model_from_json_str(text, NAME) {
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
        Ok(m) => {
            let _ = Tf::from_model(&m);
            let written = match serde_json::to_string_pretty(&m) {
                Ok(w) => w,
                Err(e) => panic!("an accepted model does not serialise: {e}"),
            };
            match model_from_json_str(&written, "written.json") {
                Ok(back) => assert_eq!(back, m, "the model changed on a write and read\n{written}"),
                Err(e) => panic!("a written model does not load: {e}\n{written}"),
            }
        }
    }
});
