//! Reference signals r(t) (ΔR in cm, t in s) and the scenario a closed loop runs.
//!
//! * Step: r = r₀ for t < t_s, r₀ + h after.
//! * Ramp (the thesis's, docs/architecture.md §3): a triangle from r₀ with slope ±v (cm/s),
//!   the direction flipping every T/2 s: with φ = t mod T, r = r₀ + v·φ for φ < T/2,
//!   r₀ + v·(T − φ) after.
//!   Thesis default v = 0.1 cm/s, T/2 = 5 s, 30 s, r₀ = the rest ΔR at the operating input.
//! * Sine: r = r₀ + A·sin(2π f t).
//! * Table: samples (tᵢ, rᵢ) from a CSV file `t,r`, linearly interpolated, strictly increasing
//!   times starting at 0; the last value is held up to the last time. [`Reference::parse_csv`]
//!   reads the `#` preamble (blank and comment lines before the first row) itself and hands
//!   the rest to the [`csv`] crate: quoted fields, a UTF-8 byte-order mark, CRLF (or CR) line
//!   endings, blank lines and `#` comment lines are read; each value is parsed with
//!   `str::parse::<f64>`, so the times and values are the file's exact floats. Errors name the
//!   file and the line (1-based, as an editor shows it) and the column when one value is at
//!   fault.
//!
//! Sampled at t_k = k·ts for k = 0 … round(duration/ts) (both ends included).
//!
//! A [`Scenario`] appends the plant checks to the main reference: a **hold** at the main
//! reference's last value for `hold` s (hunting shows there), then a **step** of `step` cm for
//! `step_duration` s. The sample index ranges of the three parts are [`Windows`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{BadValue, SimError};

/// A reference signal (see the module header).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Reference {
    /// r₀ before `at`, r₀ + `height` from `at` on.
    Step {
        /// r₀ in cm.
        initial: f64,
        /// Step height h in cm.
        height: f64,
        /// Step time t_s in s.
        at: f64,
        /// Length in s.
        duration: f64,
    },
    /// The triangle ramp.
    Ramp {
        /// r₀ in cm.
        start: f64,
        /// Slope v in cm/s (sign: initial direction).
        slope: f64,
        /// Time between direction flips T/2 in s.
        half_period: f64,
        /// Length in s.
        duration: f64,
    },
    /// r₀ + A·sin(2πft).
    Sine {
        /// r₀ in cm.
        offset: f64,
        /// A in cm.
        amplitude: f64,
        /// f in Hz.
        freq_hz: f64,
        /// Length in s.
        duration: f64,
    },
    /// Linear interpolation through (tᵢ, rᵢ).
    Table {
        /// Times in s, strictly increasing from 0.
        t: Vec<f64>,
        /// Values in cm.
        r: Vec<f64>,
    },
}

impl Reference {
    /// The thesis ramp from `start`: 0.1 cm/s, flips every 5 s, 30 s.
    pub fn thesis_ramp(start: f64) -> Self {
        Self::Ramp {
            start,
            slope: 0.1,
            half_period: 5.0,
            duration: 30.0,
        }
    }

    /// A step of `height` cm from `initial` at t = 1 s, 10 s long.
    pub fn default_step(initial: f64, height: f64) -> Self {
        Self::Step {
            initial,
            height,
            at: 1.0,
            duration: 10.0,
        }
    }

    /// A sine about `offset`: 0.25 cm amplitude at 0.1 Hz (the ramp's span and period), 30 s.
    pub fn default_sine(offset: f64) -> Self {
        Self::Sine {
            offset,
            amplitude: 0.25,
            freq_hz: 0.1,
            duration: 30.0,
        }
    }

    /// Check every parameter (finite, positive durations and periods, table shape).
    pub fn validate(&self) -> Result<(), SimError> {
        let fin = |name: &'static str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(SimError::BadReference(BadValue::new(
                    name,
                    format!("`{name}` = {v} is not a finite number"),
                )))
            }
        };
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::BadReference(BadValue::new(
                    name,
                    format!("`{name}` = {v} must be a positive number"),
                )))
            }
        };
        match self {
            Self::Step {
                initial,
                height,
                at,
                duration,
            } => {
                fin("initial", *initial)?;
                fin("height", *height)?;
                pos("duration", *duration)?;
                if !(at.is_finite() && *at >= 0.0 && at <= duration) {
                    return Err(SimError::BadReference(BadValue::new(
                        "at",
                        format!(
                            "the step time `at` = {at} s must lie within the run (0 … {duration} s)"
                        ),
                    )));
                }
            }
            Self::Ramp {
                start,
                slope,
                half_period,
                duration,
            } => {
                fin("start", *start)?;
                fin("slope", *slope)?;
                pos("half_period", *half_period)?;
                pos("duration", *duration)?;
            }
            Self::Sine {
                offset,
                amplitude,
                freq_hz,
                duration,
            } => {
                fin("offset", *offset)?;
                fin("amplitude", *amplitude)?;
                pos("freq_hz", *freq_hz)?;
                pos("duration", *duration)?;
            }
            Self::Table { t, r } => {
                if t.len() != r.len() {
                    return Err(SimError::BadReference(BadValue::new(
                        "table",
                        format!("the table has {} times but {} values", t.len(), r.len()),
                    )));
                }
                if t.len() < 2 {
                    return Err(SimError::BadReference(BadValue::new(
                        "table",
                        "a reference table needs at least two rows",
                    )));
                }
                if t[0] != 0.0 {
                    return Err(SimError::BadReference(BadValue::new(
                        "table",
                        format!("a reference table must start at t = 0, found {}", t[0]),
                    )));
                }
                for (i, w) in t.windows(2).enumerate() {
                    if !(w[1].is_finite() && w[1] > w[0]) {
                        return Err(SimError::BadReference(BadValue::new(
                            "table",
                            format!(
                                "times must increase strictly: row {} has t = {} after {}",
                                i + 2,
                                w[1],
                                w[0]
                            ),
                        )));
                    }
                }
                if let Some(i) = r.iter().position(|v| !v.is_finite()) {
                    return Err(SimError::BadReference(BadValue::new(
                        "table",
                        format!("row {} has a value that is not a finite number", i + 1),
                    )));
                }
            }
        }
        Ok(())
    }

    /// The same reference moved by `delta` cm (e.g. to another rest ΔR).
    pub fn shifted(&self, delta: f64) -> Self {
        let mut r = self.clone();
        match &mut r {
            Self::Step { initial: x, .. }
            | Self::Ramp { start: x, .. }
            | Self::Sine { offset: x, .. } => *x += delta,
            Self::Table { r, .. } => r.iter_mut().for_each(|v| *v += delta),
        }
        r
    }

    /// Length of the reference in s.
    pub fn duration(&self) -> f64 {
        match self {
            Self::Step { duration, .. }
            | Self::Ramp { duration, .. }
            | Self::Sine { duration, .. } => *duration,
            Self::Table { t, .. } => t.last().copied().unwrap_or(0.0),
        }
    }

    /// r(t) in cm (t clamped to [0, duration] for a table).
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Self::Step {
                initial,
                height,
                at,
                ..
            } => {
                if t + 1e-9 >= *at {
                    initial + height
                } else {
                    *initial
                }
            }
            Self::Ramp {
                start,
                slope,
                half_period,
                ..
            } => {
                let ph = t.rem_euclid(2.0 * half_period);
                if ph < *half_period {
                    start + slope * ph
                } else {
                    start + slope * (2.0 * half_period - ph)
                }
            }
            Self::Sine {
                offset,
                amplitude,
                freq_hz,
                ..
            } => offset + amplitude * (2.0 * std::f64::consts::PI * freq_hz * t).sin(),
            Self::Table { t: tt, r } => {
                let n = tt.len();
                if n == 0 {
                    return 0.0;
                }
                if t <= tt[0] {
                    return r[0];
                }
                if t >= tt[n - 1] {
                    return r[n - 1];
                }
                let i = tt.partition_point(|x| *x <= t).saturating_sub(1);
                let w = (t - tt[i]) / (tt[i + 1] - tt[i]);
                r[i] + w * (r[i + 1] - r[i])
            }
        }
    }

    /// Number of samples at `ts`: round(duration/ts) + 1.
    pub fn len(&self, ts: f64) -> usize {
        (self.duration() / ts).round() as usize + 1
    }

    /// The samples r_k = r(k·ts), k = 0 … round(duration/ts).
    pub fn samples(&self, ts: f64) -> Vec<f64> {
        (0..self.len(ts))
            .map(|k| self.value(k as f64 * ts))
            .collect()
    }

    /// Times (s) where the reference changes direction or jumps: the ramp's flips, the step
    /// time, the sine's extrema, a table's slope sign changes. Metrics "after the first flip"
    /// start at the first of these (a type-1 or type-2 loop has settled into the ramp by then).
    pub fn flip_times(&self) -> Vec<f64> {
        let d = self.duration();
        match self {
            Self::Step { at, .. } => vec![*at],
            Self::Ramp { half_period, .. } => {
                let mut v = Vec::new();
                let mut t = *half_period;
                while t < d - 1e-9 {
                    v.push(t);
                    t += half_period;
                }
                v
            }
            Self::Sine { freq_hz, .. } => {
                let mut v = Vec::new();
                let q = 0.25 / freq_hz;
                let mut t = q;
                while t < d - 1e-9 {
                    v.push(t);
                    t += 2.0 * q;
                }
                v
            }
            Self::Table { t, r } => {
                let mut v = Vec::new();
                let mut last_sign = 0.0;
                for i in 1..t.len() {
                    let d = r[i] - r[i - 1];
                    if d != 0.0 {
                        let s = d.signum();
                        if last_sign != 0.0 && s != last_sign {
                            v.push(t[i - 1]);
                        }
                        last_sign = s;
                    }
                }
                v
            }
        }
    }

    /// Parse a CSV reference `t,r` (a header row `t,r` is optional; lines starting with `#`
    /// are comments; fields may be quoted). Errors name `name` and the 1-based line, and the
    /// column when one value is at fault.
    ///
    /// ```
    /// use softpid::sim::Reference;
    /// let text = "\u{feff}\"t\",\"r\"\r\n0,1\r\n\"2\",\"3\"\r\n";
    /// let r = Reference::parse_csv(text, "r.csv").unwrap();
    /// assert_eq!(r.value(1.0), 2.0);
    /// let err = Reference::parse_csv("t,r\n0,1\n1,inf\n", "r.csv").unwrap_err();
    /// assert_eq!(
    ///     err.to_string(),
    ///     "r.csv, line 3: column `r`: `inf` is not a finite number"
    /// );
    /// ```
    pub fn parse_csv(text: &str, name: &str) -> Result<Self, SimError> {
        use crate::experiment::csv_io::{CsvRecords, csv_text, split_preamble, unquote};
        let mut t = Vec::new();
        let mut r = Vec::new();
        let csv = csv_text(text);
        let preamble = split_preamble(&csv);
        for (i, record) in CsvRecords::new(&preamble).enumerate() {
            let record = record.map_err(|e| SimError::Csv {
                file: name.to_string(),
                line: e.line,
                msg: e.msg,
            })?;
            let err = |msg: String| SimError::Csv {
                file: name.to_string(),
                line: record.line,
                msg,
            };
            let column = |j: usize| match j {
                0 => "column `t`".to_string(),
                1 => "column `r`".to_string(),
                _ => format!("field {}", j + 1),
            };
            if let Some(j) = record.multiline_field() {
                return Err(err(format!(
                    "{}: a quoted value runs over several lines (a `\"` is not closed)",
                    column(j)
                )));
            }
            let fields: Vec<&str> = record.fields.iter().map(unquote).collect();
            if fields.len() != 2 {
                return Err(err(format!(
                    "expected two columns `t,r`, found {}",
                    fields.len()
                )));
            }
            let line = record.text;
            match (fields[0].parse::<f64>(), fields[1].parse::<f64>()) {
                (Ok(tv), Ok(rv)) => {
                    if let Some(j) = [tv, rv].iter().position(|v| !v.is_finite()) {
                        return Err(err(format!(
                            "{}: `{}` is not a finite number",
                            column(j),
                            fields[j]
                        )));
                    }
                    if t.is_empty() && tv != 0.0 {
                        return Err(err(format!("the first time must be 0, found {tv}")));
                    }
                    if let Some(&prev) = t.last()
                        && tv <= prev
                    {
                        return Err(err(format!(
                            "times must increase strictly: {tv} after {prev}"
                        )));
                    }
                    t.push(tv);
                    r.push(rv);
                }
                // Only the first row may be the header `t,r` (any case).
                _ if i == 0 => {
                    if !(fields[0].eq_ignore_ascii_case("t") && fields[1].eq_ignore_ascii_case("r"))
                    {
                        return Err(err(format!(
                            "expected the header `t,r` or two numbers, found `{line}`"
                        )));
                    }
                }
                _ => return Err(err(format!("expected two numbers, found `{line}`"))),
            }
        }
        if t.len() < 2 {
            return Err(SimError::Csv {
                file: name.to_string(),
                line: csv.lines().count(),
                msg: "a reference file needs at least two data rows".into(),
            });
        }
        let reference = Self::Table { t, r };
        reference.validate()?;
        Ok(reference)
    }

    /// Read a CSV reference file (see [`Reference::parse_csv`]).
    pub fn load_csv(path: &Path) -> Result<Self, SimError> {
        let shown = path.display().to_string();
        let file_err = |msg: String| SimError::Csv {
            file: shown.clone(),
            line: 0,
            msg,
        };
        let bytes =
            std::fs::read(path).map_err(|e| file_err(format!("cannot read the file: {e}")))?;
        let text = String::from_utf8(bytes).map_err(|e| {
            file_err(format!(
                "not a UTF-8 text file (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ))
        })?;
        Self::parse_csv(&text, &shown)
    }
}

/// The main reference plus the plant checks (hold, then a step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// What the metrics score.
    pub main: Reference,
    /// Hold at the main reference's last value afterwards, s (0 = no hold check).
    pub hold: f64,
    /// Step height in cm after the hold (`None` = no step check).
    pub step: Option<f64>,
    /// Length of the step part in s.
    pub step_duration: f64,
}

/// Sample index ranges of a scenario's parts (half-open).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Windows {
    /// The main reference, k = 0 … n_main − 1.
    pub main: (usize, usize),
    /// The hold.
    pub hold: (usize, usize),
    /// The step.
    pub step: (usize, usize),
}

impl Scenario {
    /// The thesis scenario: the thesis ramp from `start`, 10 s hold, a 0.25 cm step for 10 s.
    pub fn thesis(start: f64) -> Self {
        Self::with_checks(Reference::thesis_ramp(start))
    }

    /// `main` followed by the default checks (10 s hold, 0.25 cm step for 10 s).
    pub fn with_checks(main: Reference) -> Self {
        Self {
            main,
            hold: 10.0,
            step: Some(0.25),
            step_duration: 10.0,
        }
    }

    /// `main` alone, no checks.
    pub fn plain(main: Reference) -> Self {
        Self {
            main,
            hold: 0.0,
            step: None,
            step_duration: 0.0,
        }
    }

    /// The same scenario moved by `delta` cm.
    pub fn shifted(&self, delta: f64) -> Self {
        Self {
            main: self.main.shifted(delta),
            ..self.clone()
        }
    }

    /// Validate the reference and the check lengths.
    pub fn validate(&self) -> Result<(), SimError> {
        self.main.validate()?;
        if !(self.hold.is_finite() && self.hold >= 0.0) {
            return Err(SimError::BadReference(BadValue::new(
                "hold",
                format!("the hold length {} s must be a number ≥ 0", self.hold),
            )));
        }
        if let Some(h) = self.step
            && !(h.is_finite() && self.step_duration.is_finite() && self.step_duration > 0.0)
        {
            return Err(SimError::BadReference(BadValue::new(
                "step",
                format!(
                    "the step check needs a finite height and a positive length, found {h} cm for {} s",
                    self.step_duration
                ),
            )));
        }
        Ok(())
    }

    /// Index ranges of the parts at `ts`.
    pub fn windows(&self, ts: f64) -> Windows {
        let n_main = self.main.len(ts);
        let n_hold = (self.hold / ts).round() as usize;
        let n_step = if self.step.is_some() {
            (self.step_duration / ts).round() as usize
        } else {
            0
        };
        Windows {
            main: (0, n_main),
            hold: (n_main, n_main + n_hold),
            step: (n_main + n_hold, n_main + n_hold + n_step),
        }
    }

    /// All reference samples at `ts`: the main part, the hold, the step.
    pub fn samples(&self, ts: f64) -> Vec<f64> {
        let w = self.windows(ts);
        let mut r = self.main.samples(ts);
        let last = r.last().copied().unwrap_or(0.0);
        r.resize(w.hold.1, last);
        r.resize(w.step.1, last + self.step.unwrap_or(0.0));
        r
    }
}
