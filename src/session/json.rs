//! Reading session JSON: serde_json's parser (RFC 8259, no extensions) with its
//! `float_roundtrip` feature, so every float is parsed correctly rounded and a value written
//! in its shortest round-trip form (as serde_json writes it) reads back bit for bit —
//! subnormals, ±0 and extreme exponents included.
//!
//! [`parse`] builds the [`serde_json::Value`] through one validating visitor that adds what
//! serde_json alone does not check:
//!
//! * a duplicate key in any object is an error naming the key (serde_json would silently keep
//!   the last);
//! * nesting of arrays and objects is capped at [`MAX_DEPTH`] levels (checked before
//!   descending, so a hostile file cannot exhaust the stack; serde_json's own recursion limit
//!   is switched off in favour of this one).
//!
//! Integers without fraction or exponent become `u64`/`i64` when they fit, else `f64`;
//! numbers beyond the f64 range are an error. Errors carry the 1-based line and column
//! (serde_json's position: for a duplicate key, just after the key).

use std::fmt;

use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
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

/// Parse one JSON document (surrounding whitespace allowed).
pub fn parse(text: &str) -> Result<Value, SyntaxError> {
    let mut de = serde_json::Deserializer::from_str(text);
    de.disable_recursion_limit();
    let value = Checked { depth: 0 }
        .deserialize(&mut de)
        .and_then(|v| de.end().map(|()| v))
        .map_err(|e| {
            let at = format!(" at line {} column {}", e.line(), e.column());
            let msg = e.to_string();
            SyntaxError {
                line: e.line(),
                column: e.column(),
                msg: msg.strip_suffix(&at).unwrap_or(&msg).to_string(),
            }
        })?;
    Ok(value)
}

/// The visitor of one value at nesting `depth` (the number of enclosing arrays and objects).
#[derive(Clone, Copy)]
struct Checked {
    depth: usize,
}

impl Checked {
    fn enter<E: de::Error>(self) -> Result<Checked, E> {
        if self.depth >= MAX_DEPTH {
            return Err(E::custom(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        Ok(Checked {
            depth: self.depth + 1,
        })
    }
}

impl<'de> DeserializeSeed<'de> for Checked {
    type Value = Value;

    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Checked {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Value, E> {
        Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| E::custom("number out of range"))
    }

    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_owned()))
    }

    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }

    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let inner = self.enter()?;
        let mut v = Vec::new();
        while let Some(x) = seq.next_element_seed(inner)? {
            v.push(x);
        }
        Ok(Value::Array(v))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let inner = self.enter()?;
        let mut m = Map::new();
        while let Some(k) = map.next_key::<String>()? {
            if m.contains_key(&k) {
                return Err(de::Error::custom(format!("duplicate key `{k}`")));
            }
            let v = map.next_value_seed(inner)?;
            m.insert(k, v);
        }
        Ok(Value::Object(m))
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

    /// Every f64 serde_json writes reads back with the same bits: a pseudo-random walk over
    /// the whole exponent range, plus the edge cases (±0, the subnormals, the extremes).
    #[test]
    fn every_written_float_reads_back_bit_identical() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            5e-324,
            -5e-324,
            2.225_073_858_507_201e-308, // largest subnormal
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            1.0 - f64::EPSILON / 2.0,
            9_007_199_254_740_993.0,
            1e300 * 1.7,
            0.1,
            1.0 / 3.0,
        ];
        let mut bits = 0x9E37_79B9_7F4A_7C15_u64;
        for _ in 0..20_000 {
            // xorshift over the bit patterns: every exponent, subnormals included.
            bits ^= bits << 13;
            bits ^= bits >> 7;
            bits ^= bits << 17;
            let x = f64::from_bits(bits);
            if x.is_finite() {
                xs.push(x);
            }
        }
        for x in xs {
            let t = serde_json::to_string(&x).unwrap();
            let back = parse(&format!("[{t}]")).unwrap()[0].as_f64().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{t}");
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
        let e = parse("{\n  \"a\": [1,\n  2,,]}").unwrap_err();
        assert_eq!((e.line, e.column), (3, 5));
    }

    #[test]
    fn a_duplicate_key_anywhere_is_an_error_naming_it_and_its_line() {
        let e = parse("{\"a\": 1,\n \"b\": [{\"k\": 1},\n {\"k\": 2, \"k\": 3}]}").unwrap_err();
        assert_eq!(e.msg, "duplicate key `k`");
        assert_eq!(e.line, 3);
        assert!(
            parse("{\"k\": {\"k\": 1}}").is_ok(),
            "same key at two levels"
        );
    }

    #[test]
    fn nesting_is_capped_at_max_depth() {
        let ok = format!("{}{}", "[".repeat(MAX_DEPTH), "]".repeat(MAX_DEPTH));
        assert!(parse(&ok).is_ok());
        let objs = format!("{}1{}", "{\"a\":".repeat(MAX_DEPTH), "}".repeat(MAX_DEPTH));
        assert!(parse(&objs).is_ok());
        let deep = format!("{}{}", "[".repeat(MAX_DEPTH + 1), "]".repeat(MAX_DEPTH + 1));
        let e = parse(&deep).unwrap_err();
        assert!(e.msg.contains("nesting deeper than 128"), "{}", e.msg);
        let hostile = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
        assert!(parse(&hostile).unwrap_err().msg.contains("nesting"));
    }
}
