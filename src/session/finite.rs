//! A serde serializer that writes nothing and fails at the first NaN or ±∞, with its JSON
//! path: the generic guarantee that a session file never holds a non-finite number
//! (serde_json would write it as `null` and then fail to read the file back), for every
//! section, including result sections that carry many numbers (traces, tables).

use serde::ser::{self, Serialize};

/// The first non-finite number found: its JSON path and value.
#[derive(Debug)]
pub struct NonFinite {
    /// JSON path (`controller.result.margins.gm`, `simulation.trace.samples[12].u`).
    pub path: String,
    /// The value (NaN or ±∞), as text; or a serialiser message.
    pub msg: String,
}

impl std::fmt::Display for NonFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.msg)
    }
}

impl std::error::Error for NonFinite {}

impl ser::Error for NonFinite {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        NonFinite {
            path: String::new(),
            msg: msg.to_string(),
        }
    }
}

/// Largest magnitude a figure of a diverged run is stored with (cm or actuation units).
pub const DIVERGED_FIGURE: f64 = 1e300;

/// Make every figure of a candidate's run metrics a finite number: a run that blew up before
/// the divergence bound caught it can leave ±∞ or NaN in its error integrals; such a figure
/// is stored as ±[`DIVERGED_FIGURE`] (NaN as +), and the run's verdict (`stable`,
/// `diverged_at`, the step check) already says it diverged.
pub fn sanitise_metrics(m: &mut crate::sim::RunMetrics) {
    let fix = |v: &mut f64| {
        if v.is_nan() {
            *v = DIVERGED_FIGURE;
        } else if v.is_infinite() {
            *v = DIVERGED_FIGURE.copysign(*v);
        }
    };
    let mut figures: Vec<&mut f64> = Vec::new();
    for w in [&mut m.main, &mut m.after_first_flip] {
        figures.extend([
            &mut w.rmse,
            &mut w.iae,
            &mut w.ise,
            &mut w.max_abs_error,
            &mut w.control_effort,
            &mut w.saturated_s,
        ]);
    }
    for seg in &mut m.segments {
        figures.extend([&mut seg.start, &mut seg.end, &mut seg.mean_error]);
    }
    figures.extend(m.diverged_at.as_mut());
    if let Some((o, st)) = &mut m.main_step {
        figures.push(o);
        figures.extend(st.as_mut());
    }
    if let Some(h) = &mut m.hold {
        figures.extend([
            &mut h.ptp_y,
            &mut h.ptp_u,
            &mut h.freq_y_hz,
            &mut h.amp_y,
            &mut h.freq_u_hz,
        ]);
    }
    if let Some(st) = &mut m.step {
        figures.extend([
            &mut st.overshoot_pct,
            &mut st.saturated_fraction,
            &mut st.max_abs_error_end,
        ]);
        figures.extend(st.settling_time.as_mut());
    }
    for v in figures {
        fix(v);
    }
}

/// Check every float of `v`; `Err` names the first non-finite one.
pub fn check<T: Serialize + ?Sized>(v: &T) -> Result<(), NonFinite> {
    let mut c = Checker { path: Vec::new() };
    v.serialize(&mut c)
}

enum Seg {
    Key(String),
    Index(usize),
}

struct Checker {
    path: Vec<Seg>,
}

impl Checker {
    fn path(&self) -> String {
        let mut s = String::new();
        for seg in &self.path {
            match seg {
                Seg::Key(k) => {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(k);
                }
                Seg::Index(i) => {
                    s.push('[');
                    s.push_str(&i.to_string());
                    s.push(']');
                }
            }
        }
        if s.is_empty() { ".".into() } else { s }
    }

    /// A compound value begins (a variant's name is pushed onto the path until its `end`).
    fn begin(&mut self, variant: Option<&str>) -> Result<Compound<'_>, NonFinite> {
        if let Some(v) = variant {
            self.path.push(Seg::Key(v.to_string()));
        }
        Ok(Compound { c: self, index: 0 })
    }

    fn float(&self, v: f64) -> Result<(), NonFinite> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(NonFinite {
                path: self.path(),
                msg: format!("expected a finite number, found {v}"),
            })
        }
    }
}

type R = Result<(), NonFinite>;

/// Sequence / tuple / map / struct visitor that tracks the index or key.
struct Compound<'a> {
    c: &'a mut Checker,
    index: usize,
}

impl Compound<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        self.c.path.push(Seg::Index(self.index));
        self.index += 1;
        let r = v.serialize(&mut *self.c);
        self.c.path.pop();
        r
    }

    fn field<T: Serialize + ?Sized>(&mut self, key: &str, v: &T) -> R {
        self.c.path.push(Seg::Key(key.to_string()));
        let r = v.serialize(&mut *self.c);
        self.c.path.pop();
        r
    }
}

/// `impl ser::$trait for Compound` whose `$method` visits an element (`element`, tracking
/// the index) or a field (`field`, tracking the key); `$pop` for the variants, whose
/// variant name was pushed when they began.
macro_rules! compound {
    ($trait:ident, $method:ident, element, $pop:literal) => {
        impl ser::$trait for Compound<'_> {
            type Ok = ();
            type Error = NonFinite;
            fn $method<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
                self.element(v)
            }
            fn end(self) -> R {
                if $pop {
                    self.c.path.pop();
                }
                Ok(())
            }
        }
    };
    ($trait:ident, $method:ident, field, $pop:literal) => {
        impl ser::$trait for Compound<'_> {
            type Ok = ();
            type Error = NonFinite;
            fn $method<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> R {
                self.field(key, v)
            }
            fn end(self) -> R {
                if $pop {
                    self.c.path.pop();
                }
                Ok(())
            }
        }
    };
}

compound!(SerializeSeq, serialize_element, element, false);
compound!(SerializeTuple, serialize_element, element, false);
compound!(SerializeTupleStruct, serialize_field, element, false);
compound!(SerializeTupleVariant, serialize_field, element, true);
compound!(SerializeStruct, serialize_field, field, false);
compound!(SerializeStructVariant, serialize_field, field, true);

impl ser::SerializeMap for Compound<'_> {
    type Ok = ();
    type Error = NonFinite;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, _k: &T) -> R {
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        self.element(v)
    }
    fn end(self) -> R {
        Ok(())
    }
}

/// The compound variants: their name goes onto the path until their `end`.
macro_rules! variants {
    ($($name:ident),*) => {
        $(fn $name(
            self,
            _: &'static str,
            _: u32,
            variant: &'static str,
            _: usize,
        ) -> Result<Compound<'a>, NonFinite> {
            self.begin(Some(variant))
        })*
    };
}

/// `fn $name(self, _: $t) -> R { Ok(()) }` for each scalar that holds no float.
macro_rules! ignore_scalars {
    ($($name:ident: $t:ty),* $(,)?) => {
        $(fn $name(self, _: $t) -> R {
            Ok(())
        })*
    };
}

impl<'a> ser::Serializer for &'a mut Checker {
    type Ok = ();
    type Error = NonFinite;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Compound<'a>;
    type SerializeMap = Compound<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Compound<'a>;

    ignore_scalars!(
        serialize_bool: bool,
        serialize_i8: i8,
        serialize_i16: i16,
        serialize_i32: i32,
        serialize_i64: i64,
        serialize_u8: u8,
        serialize_u16: u16,
        serialize_u32: u32,
        serialize_u64: u64,
        serialize_char: char,
        serialize_str: &str,
        serialize_bytes: &[u8],
    );
    fn serialize_f32(self, v: f32) -> R {
        self.float(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> R {
        self.float(v)
    }
    fn serialize_none(self) -> R {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> R {
        v.serialize(self)
    }
    fn serialize_unit(self) -> R {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> R {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> R {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> R {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> R {
        self.path.push(Seg::Key(variant.to_string()));
        let r = v.serialize(&mut *self);
        self.path.pop();
        r
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Compound<'a>, NonFinite> {
        self.begin(None)
    }
    fn serialize_tuple(self, _: usize) -> Result<Compound<'a>, NonFinite> {
        self.begin(None)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, NonFinite> {
        self.begin(None)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Compound<'a>, NonFinite> {
        self.begin(None)
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, NonFinite> {
        self.begin(None)
    }
    variants!(serialize_tuple_variant, serialize_struct_variant);
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[derive(serde::Serialize)]
    struct Inner {
        v: Vec<f64>,
    }

    #[derive(serde::Serialize)]
    struct Outer {
        a: f64,
        inner: Option<Inner>,
        pair: (f64, f64),
    }

    #[test]
    fn names_the_path_of_the_first_non_finite_number() {
        let ok = Outer {
            a: 1.0,
            inner: Some(Inner { v: vec![1.0, 2.0] }),
            pair: (0.0, -0.0),
        };
        assert!(check(&ok).is_ok());
        let bad = Outer {
            inner: Some(Inner {
                v: vec![1.0, f64::NAN],
            }),
            ..ok
        };
        assert_eq!(check(&bad).unwrap_err().path, "inner.v[1]");
        let bad = Outer {
            a: 0.0,
            inner: None,
            pair: (1.0, f64::INFINITY),
        };
        assert_eq!(check(&bad).unwrap_err().path, "pair[1]");
    }
}
