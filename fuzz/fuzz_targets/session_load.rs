//! Fuzz target: the session loader never panics, whatever the bytes, and whatever it
//! accepts saves and loads back to an equal session with a byte-identical second save.
#![no_main]

use libfuzzer_sys::fuzz_target;
use softpid::session::Session;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok((s, _warnings)) = Session::from_json_str(text, "fuzz.json") {
        let Ok(saved) = s.to_json_string() else {
            panic!("a loaded session failed to serialise");
        };
        let (back, w) = match Session::from_json_str(&saved, "resaved.json") {
            Ok(x) => x,
            Err(e) => panic!("a saved session does not load: {e}"),
        };
        assert!(w.is_empty(), "warnings on a saved session: {w:?}");
        assert_eq!(back, s);
        assert_eq!(back.to_json_string().ok().as_deref(), Some(saved.as_str()));
    }
});
