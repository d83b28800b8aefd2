//! The plant protocol's messages (docs/architecture.md §3.11): newline-delimited JSON, one
//! object per line, tagged by `type`.
//!
//! Plant → softpid: [`PlantMsg::Hello`] (first, unprompted), [`PlantMsg::Sample`] (the reply
//! to a reset or a step), [`PlantMsg::Bye`], [`PlantMsg::Error`]. softpid → plant:
//! [`HostMsg::Reset`], [`HostMsg::Step`], [`HostMsg::Close`]. Units: `ts` and `t` in s, `u` in
//! the plant's input unit (softpid's actuation units for a simulated finger), `y` = ΔR in cm
//! unless the hello's `output.unit` says otherwise. Floats are written with the shortest
//! representation that reads back as the same f64 (serde_json), so a model served over the
//! protocol reproduces the in-process run bit for bit.

use serde::{Deserialize, Serialize};

/// The protocol version this build speaks.
pub const PROTOCOL_VERSION: u32 = 1;

/// The plant's declared input: the range softpid clamps to, an optional rate limit, the safe
/// input and the physical unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    /// Smallest input the plant accepts.
    pub min: f64,
    /// Largest input the plant accepts.
    pub max: f64,
    /// Largest |u_k − u_{k−1}|/ts in input units per second; `None`: no rate limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// The input sent on error, cancel and close; `None`: the run's operating input u₀.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safe: Option<f64>,
    /// The input's physical unit (e.g. "kPa"); `None`: softpid's actuation units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
}

/// The plant's declared measurement.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Unit of y (default "cm").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// How y is obtained from the sensor (free text, shown in the session and report).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<String>,
}

/// The plant's hello: who it is and what it accepts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// Protocol version ([`PROTOCOL_VERSION`]).
    pub protocol: u32,
    /// The plant's name, used in errors, sessions and reports.
    pub name: String,
    /// Sample time in s at which the plant holds each input.
    pub ts: f64,
    /// The input it accepts.
    pub input: InputSpec,
    /// The measurement it returns.
    #[serde(default)]
    pub output: OutputSpec,
    /// Names of the extra channels of every sample, in order.
    #[serde(default)]
    pub channels: Vec<String>,
    /// True for a deterministic simulator (a rerun gives the same numbers).
    #[serde(default)]
    pub reproducible: bool,
    /// True when the plant takes a tip force in `step` (a contact: `[forward, up]` in the
    /// finger's simulation force units, as `environment.tip_force`); the robust
    /// qualification's contact run needs it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tip_force: bool,
}

impl Hello {
    /// Check the declared numbers: a positive finite ts, a finite ordered input range, a
    /// positive rate and a safe input inside the range when given. Returns the field at fault
    /// and why.
    pub fn validate(&self) -> Result<(), String> {
        if self.protocol != PROTOCOL_VERSION {
            return Err(format!(
                "protocol {} is not supported (this softpid speaks protocol {PROTOCOL_VERSION})",
                self.protocol
            ));
        }
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(format!("ts = {} is not a positive sample time", self.ts));
        }
        let i = &self.input;
        if !(i.min.is_finite() && i.max.is_finite() && i.min < i.max) {
            return Err(format!(
                "input.min = {} and input.max = {} are not a finite range with min < max",
                i.min, i.max
            ));
        }
        if let Some(r) = i.rate
            && !(r.is_finite() && r > 0.0)
        {
            return Err(format!("input.rate = {r} is not a positive rate"));
        }
        if let Some(s) = i.safe
            && !(s.is_finite() && s >= i.min && s <= i.max)
        {
            return Err(format!(
                "input.safe = {s} is outside the input range [{}, {}]",
                i.min, i.max
            ));
        }
        Ok(())
    }
}

/// A message from the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum PlantMsg {
    /// The first line.
    Hello(Hello),
    /// The measurement at sample `k`.
    Sample {
        /// Sample index (0 after a reset; the step's k + 1 after a step).
        k: usize,
        /// Time of the measurement in s.
        t: f64,
        /// Measured output.
        y: f64,
        /// Extra channels, one per name in the hello.
        #[serde(default)]
        channels: Vec<f64>,
    },
    /// Reply to a close.
    Bye,
    /// The plant failed; the run stops with this message.
    Error {
        /// What went wrong, in the plant's words.
        message: String,
    },
}

/// A message to the plant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum HostMsg {
    /// Bring the plant to rest at input `rest` (`None`: its initial state) and restart time.
    Reset {
        /// The rest input, or `None`.
        rest: Option<f64>,
    },
    /// Hold `u` from t_k for one sample.
    Step {
        /// Sample index.
        k: usize,
        /// The input (already clamped to the declared range and rate).
        u: f64,
        /// The total tip force from this step on (sent only when it changes, and only to a
        /// plant whose hello declares `tip_force`); absent: unchanged.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        tip_force: Option<[f64; 2]>,
    },
    /// Apply the safe input `u` and exit.
    Close {
        /// The safe input.
        u: f64,
    },
}

/// One line of JSON (no trailing newline) for `msg`.
pub fn encode<T: Serialize>(msg: &T) -> String {
    // Serialising these plain structs cannot fail (no maps with non-string keys); non-finite
    // floats become `null`, which the reader refuses, so they are caught on the other side.
    serde_json::to_string(msg)
        .unwrap_or_else(|e| format!("{{\"type\":\"error\",\"message\":\"{e}\"}}"))
}

/// Parse one line from the plant; the error is a short sentence (the serde message without
/// its position, the line being one line).
pub fn decode_plant(line: &str) -> Result<PlantMsg, String> {
    serde_json::from_str(line.trim_end()).map_err(|e| describe(&e, line))
}

/// Parse one line from softpid (for plants written in Rust, e.g. `softpid plant`).
pub fn decode_host(line: &str) -> Result<HostMsg, String> {
    serde_json::from_str(line.trim_end()).map_err(|e| describe(&e, line))
}

fn describe(e: &serde_json::Error, line: &str) -> String {
    let shown: String = line.trim_end().chars().take(60).collect();
    let more = if line.trim_end().chars().count() > 60 {
        "…"
    } else {
        ""
    };
    let what = e.to_string();
    let what = what.split(" at line ").next().unwrap_or(&what).to_string();
    format!("`{shown}{more}` is not a protocol message ({what})")
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_through_one_line_of_json() {
        let h = PlantMsg::Hello(Hello {
            protocol: 1,
            name: "p".into(),
            ts: 0.01,
            input: InputSpec {
                min: 0.0,
                max: 40.0,
                rate: None,
                safe: Some(27.5),
                unit: Some("kPa".into()),
            },
            output: OutputSpec::default(),
            channels: vec!["q1".into()],
            reproducible: true,
            tip_force: true,
        });
        let line = encode(&h);
        assert!(!line.contains('\n'));
        assert_eq!(decode_plant(&line).unwrap(), h);
        let s = PlantMsg::Sample {
            k: 3,
            t: 0.03,
            y: 1.270_440_235_085_793_3,
            channels: vec![0.1],
        };
        assert_eq!(decode_plant(&encode(&s)).unwrap(), s);
        for m in [
            HostMsg::Reset { rest: None },
            HostMsg::Reset { rest: Some(27.5) },
            HostMsg::Step {
                k: 7,
                u: 25.0,
                tip_force: None,
            },
            HostMsg::Step {
                k: 8,
                u: 25.0,
                tip_force: Some([0.0, 0.0123]),
            },
            HostMsg::Close { u: 27.5 },
        ] {
            assert_eq!(decode_host(&encode(&m)).unwrap(), m);
        }
        // A step without a tip force is the protocol-1 line it always was.
        assert_eq!(
            encode(&HostMsg::Step {
                k: 7,
                u: 25.0,
                tip_force: None
            }),
            r#"{"type":"step","k":7,"u":25.0}"#
        );
        assert_eq!(
            encode(&HostMsg::Reset { rest: None }),
            r#"{"type":"reset","rest":null}"#
        );
    }

    #[test]
    fn a_garbage_line_is_refused_with_the_line_quoted() {
        let e = decode_plant("hello there").expect_err("refused");
        assert!(
            e.starts_with("`hello there` is not a protocol message"),
            "{e}"
        );
        let e = decode_plant(r#"{"type":"sample","k":1,"t":0.0}"#).expect_err("refused");
        assert!(e.contains("missing field `y`"), "{e}");
    }

    #[test]
    fn a_hello_with_an_empty_input_range_is_refused() {
        let mut h = Hello {
            protocol: 1,
            name: "p".into(),
            ts: 0.01,
            input: InputSpec {
                min: 5.0,
                max: 5.0,
                rate: None,
                safe: None,
                unit: None,
            },
            output: OutputSpec::default(),
            channels: vec![],
            reproducible: false,
            tip_force: false,
        };
        assert!(h.validate().expect_err("refused").contains("input.min = 5"));
        h.input.max = 40.0;
        assert_eq!(h.validate(), Ok(()));
        h.ts = 0.0;
        assert!(h.validate().expect_err("refused").contains("ts = 0"));
    }
}
