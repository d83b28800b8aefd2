//! A strict JSON reader into [`serde_json::Value`] whose numbers are exact: every float is
//! parsed by Rust's correctly rounded `str::parse::<f64>`, so a value written in its shortest
//! round-trip form (as serde_json writes it) reads back bit for bit.
//!
//! Why not serde_json's own parser: without its `float_roundtrip` feature it may be one unit
//! in the last place off for 16–17-digit numbers, and that feature is crate-wide, changing
//! how every other part of softpid reads JSON (model files included), which the simulation
//! tests are sensitive to. Sessions need exactness; this reader gives it locally.
//!
//! RFC 8259 grammar, no extensions; nesting is capped at [`MAX_DEPTH`]; duplicate keys are
//! an error (serde_json would silently keep the last); integers without fraction or exponent
//! become `u64`/`i64` when they fit (as serde_json does), else `f64`; numbers beyond the f64
//! range are an error.

use serde_json::{Map, Number, Value};

/// Deepest nesting of arrays and objects accepted.
pub const MAX_DEPTH: usize = 128;

/// A syntax error with its 1-based position.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyntaxError {
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
    /// What is wrong.
    pub msg: String,
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    depth: usize,
}

/// Parse one JSON document (surrounding whitespace allowed).
pub fn parse(text: &str) -> Result<Value, SyntaxError> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
        depth: 0,
    };
    p.ws();
    let v = p.value()?;
    p.ws();
    if p.i < p.s.len() {
        return Err(p.err("trailing characters after the JSON document"));
    }
    Ok(v)
}

impl Parser<'_> {
    fn err(&self, msg: impl Into<String>) -> SyntaxError {
        let upto = &self.s[..self.i.min(self.s.len())];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        let start = upto.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
        let column = String::from_utf8_lossy(&upto[start..]).chars().count() + 1;
        SyntaxError {
            line,
            column,
            msg: msg.into(),
        }
    }

    fn eof(&self, what: &str) -> SyntaxError {
        self.err(format!("EOF while parsing {what}"))
    }

    fn ws(&mut self) {
        while let Some(&b) = self.s.get(self.i) {
            if matches!(b, b' ' | b'\t' | b'\n' | b'\r') {
                self.i += 1;
            } else {
                break;
            }
        }
    }

    fn value(&mut self) -> Result<Value, SyntaxError> {
        match self.s.get(self.i) {
            None => Err(self.eof("a value")),
            Some(b'{') => self.object(),
            Some(b'[') => self.array(),
            Some(b'"') => Ok(Value::String(self.string()?)),
            Some(b't') => self.literal("true", Value::Bool(true)),
            Some(b'f') => self.literal("false", Value::Bool(false)),
            Some(b'n') => self.literal("null", Value::Null),
            Some(b'-' | b'0'..=b'9') => self.number(),
            Some(_) => Err(self.err("expected a value")),
        }
    }

    fn literal(&mut self, word: &str, v: Value) -> Result<Value, SyntaxError> {
        let end = self.i + word.len();
        if self.s.get(self.i..end) == Some(word.as_bytes()) {
            self.i = end;
            Ok(v)
        } else if end > self.s.len() && word.as_bytes().starts_with(&self.s[self.i..]) {
            self.i = self.s.len();
            Err(self.eof("a value"))
        } else {
            Err(self.err("expected a value"))
        }
    }

    fn enter(&mut self) -> Result<(), SyntaxError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.err(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        Ok(())
    }

    fn array(&mut self) -> Result<Value, SyntaxError> {
        self.enter()?;
        self.i += 1;
        let mut v = Vec::new();
        self.ws();
        if self.s.get(self.i) == Some(&b']') {
            self.i += 1;
            self.depth -= 1;
            return Ok(Value::Array(v));
        }
        loop {
            self.ws();
            v.push(self.value()?);
            self.ws();
            match self.s.get(self.i) {
                Some(b',') => self.i += 1,
                Some(b']') => {
                    self.i += 1;
                    self.depth -= 1;
                    return Ok(Value::Array(v));
                }
                None => return Err(self.eof("a list")),
                Some(_) => return Err(self.err("expected `,` or `]`")),
            }
        }
    }

    fn object(&mut self) -> Result<Value, SyntaxError> {
        self.enter()?;
        self.i += 1;
        let mut m = Map::new();
        self.ws();
        if self.s.get(self.i) == Some(&b'}') {
            self.i += 1;
            self.depth -= 1;
            return Ok(Value::Object(m));
        }
        loop {
            self.ws();
            match self.s.get(self.i) {
                Some(b'"') => {}
                None => return Err(self.eof("an object")),
                Some(_) => return Err(self.err("expected a key in double quotes")),
            }
            let key_at = self.i;
            let k = self.string()?;
            self.ws();
            match self.s.get(self.i) {
                Some(b':') => self.i += 1,
                None => return Err(self.eof("an object")),
                Some(_) => return Err(self.err("expected `:`")),
            }
            self.ws();
            let v = self.value()?;
            if m.contains_key(&k) {
                self.i = key_at;
                return Err(self.err(format!("duplicate key `{k}`")));
            }
            m.insert(k, v);
            self.ws();
            match self.s.get(self.i) {
                Some(b',') => self.i += 1,
                Some(b'}') => {
                    self.i += 1;
                    self.depth -= 1;
                    return Ok(Value::Object(m));
                }
                None => return Err(self.eof("an object")),
                Some(_) => return Err(self.err("expected `,` or `}`")),
            }
        }
    }

    fn hex4(&mut self) -> Result<u32, SyntaxError> {
        let h = self
            .s
            .get(self.i..self.i + 4)
            .ok_or_else(|| self.eof("a string"))?;
        let t = std::str::from_utf8(h).map_err(|_| self.err("invalid \\u escape"))?;
        let v = u32::from_str_radix(t, 16).map_err(|_| self.err("invalid \\u escape"))?;
        self.i += 4;
        Ok(v)
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        self.i += 1; // opening quote
        let mut out = String::new();
        let mut run = self.i;
        loop {
            let Some(&b) = self.s.get(self.i) else {
                return Err(self.eof("a string"));
            };
            match b {
                b'"' => {
                    out.push_str(self.slice(run, self.i)?);
                    self.i += 1;
                    return Ok(out);
                }
                b'\\' => {
                    out.push_str(self.slice(run, self.i)?);
                    self.i += 1;
                    let Some(&e) = self.s.get(self.i) else {
                        return Err(self.eof("a string"));
                    };
                    self.i += 1;
                    match e {
                        b'"' => out.push('"'),
                        b'\\' => out.push('\\'),
                        b'/' => out.push('/'),
                        b'b' => out.push('\u{8}'),
                        b'f' => out.push('\u{c}'),
                        b'n' => out.push('\n'),
                        b'r' => out.push('\r'),
                        b't' => out.push('\t'),
                        b'u' => {
                            let hi = self.hex4()?;
                            let c = if (0xD800..0xDC00).contains(&hi) {
                                if self.s.get(self.i..self.i + 2) != Some(b"\\u") {
                                    return Err(self.err("unpaired surrogate in \\u escape"));
                                }
                                self.i += 2;
                                let lo = self.hex4()?;
                                if !(0xDC00..0xE000).contains(&lo) {
                                    return Err(self.err("unpaired surrogate in \\u escape"));
                                }
                                0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00)
                            } else if (0xDC00..0xE000).contains(&hi) {
                                return Err(self.err("unpaired surrogate in \\u escape"));
                            } else {
                                hi
                            };
                            out.push(
                                char::from_u32(c).ok_or_else(|| self.err("invalid \\u escape"))?,
                            );
                        }
                        _ => return Err(self.err("invalid escape in a string")),
                    }
                    run = self.i;
                }
                0..=0x1f => return Err(self.err("control character in a string")),
                _ => self.i += 1,
            }
        }
    }

    fn slice(&self, a: usize, z: usize) -> Result<&str, SyntaxError> {
        // The input is a &str and runs end at ASCII bytes, so this cannot fail.
        std::str::from_utf8(&self.s[a..z]).map_err(|_| self.err("invalid UTF-8 in a string"))
    }

    fn digits(&mut self) -> usize {
        let a = self.i;
        while self.s.get(self.i).is_some_and(u8::is_ascii_digit) {
            self.i += 1;
        }
        self.i - a
    }

    fn number(&mut self) -> Result<Value, SyntaxError> {
        let start = self.i;
        if self.s.get(self.i) == Some(&b'-') {
            self.i += 1;
        }
        match self.s.get(self.i) {
            Some(b'0') => self.i += 1,
            Some(b'1'..=b'9') => {
                self.digits();
            }
            None => return Err(self.eof("a number")),
            Some(_) => return Err(self.err("invalid number")),
        }
        let mut float = false;
        if self.s.get(self.i) == Some(&b'.') {
            float = true;
            self.i += 1;
            if self.digits() == 0 {
                return Err(if self.i >= self.s.len() {
                    self.eof("a number")
                } else {
                    self.err("invalid number")
                });
            }
        }
        if matches!(self.s.get(self.i), Some(b'e' | b'E')) {
            float = true;
            self.i += 1;
            if matches!(self.s.get(self.i), Some(b'+' | b'-')) {
                self.i += 1;
            }
            if self.digits() == 0 {
                return Err(if self.i >= self.s.len() {
                    self.eof("a number")
                } else {
                    self.err("invalid number")
                });
            }
        }
        let text = self.slice(start, self.i)?;
        if !float {
            if let Ok(v) = text.parse::<u64>() {
                return Ok(Value::Number(v.into()));
            }
            if let Ok(v) = text.parse::<i64>() {
                return Ok(Value::Number(v.into()));
            }
        }
        let v: f64 = text.parse().map_err(|_| self.err("invalid number"))?;
        match Number::from_f64(v) {
            Some(n) => Ok(Value::Number(n)),
            None => {
                self.i = start;
                Err(self.err("number out of range"))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn agrees_with_serde_json_on_documents() {
        let text = r#" {"a": [1, -2, 3.5e-3, 18446744073709551615, -9223372036854775808, 0.25],
            "s": "x\"\\\/\b\f\n\r\t\u00e9\ud83d\ude00", "t": true, "f": false, "n": null, "o": {}, "e": []} "#;
        let v = parse(text).unwrap();
        let w: Value = serde_json::from_str(text).unwrap();
        assert_eq!(v, w);
        assert_eq!(
            parse("0.30000000000000004").unwrap().as_f64().unwrap(),
            0.1 + 0.2
        );
    }

    #[test]
    fn floats_read_back_bit_for_bit() {
        let mut x = 0.1f64;
        for _ in 0..2000 {
            x = (x * 1.618_033_988_749_895 + 0.377).fract()
                * 10f64.powi(((x * 1e6) as i32 % 600) - 300);
            let t = serde_json::to_string(&x).unwrap();
            assert_eq!(
                parse(&t).unwrap().as_f64().unwrap().to_bits(),
                x.to_bits(),
                "{t}"
            );
        }
    }

    #[test]
    fn rejects_what_json_does_not_allow() {
        for bad in [
            "",
            "[1,]",
            "{\"a\":1,}",
            "01",
            "1.",
            ".5",
            "+1",
            "NaN",
            "1e999",
            "[1 2]",
            "\"a",
            "{\"a\" 1}",
            "{\"a\":1,\"a\":2}",
            "\"\\x\"",
            "\"\\ud800\"",
            "tru",
            "[",
            "\"\u{1}\"",
            "1 2",
        ] {
            assert!(parse(bad).is_err(), "accepted {bad:?}");
        }
        let deep = format!("{}{}", "[".repeat(200), "]".repeat(200));
        assert!(parse(&deep).unwrap_err().msg.contains("nesting"));
        let e = parse("{\n  \"a\": [1,\n  2,,]}").unwrap_err();
        assert_eq!((e.line, e.column), (3, 5));
    }
}
