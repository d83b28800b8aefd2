//! Design checks: warnings about a valid design that may still identify the plant poorly.
//!
//! [`check_design`] returns typed [`DesignWarning`]s (each with a message via `Display`); an
//! invalid design is an error instead ([`PrbsDesign::validate`]). The rules:
//!
//! * **Hold time vs the plant's dominant time scale T** (s): the period of the slowest mode
//!   (1/f₁ for an oscillating plant such as the finger) or 2π·τ for a first-order lag of time
//!   constant τ (the period at its corner frequency). The binary sequence's spectrum is
//!   ∝ sinc²(π f·hold); the dominant frequency 1/T should sit in its main lobe, no more than
//!   about 10 dB down, and the lobe should not spread most of the power far above it. No
//!   warning when **T/20 ≤ hold ≤ 0.75·T**. Above 0.75·T the spectrum at 1/T is more than
//!   ~10.5 dB below its low-frequency level (the first null 1/hold approaches 1/T); below T/20
//!   the −3 dB band 0.44/hold extends beyond ~9 times the dominant frequency, so most of the
//!   input power excites nothing of interest. The thesis design (hold 0.1 s, first-mode period
//!   0.16 s, ratio 0.625, −6.5 dB at the mode) does not warn.
//! * **Persistence of excitation for model order n** (na = nb = nc = n, as `identify`'s order
//!   table): the input regressors of an ARX/ARMAX model of order n span na + nb = 2n lags, so
//!   the input must be persistently exciting of order 2n. A binary sequence is taken as PE of
//!   an order no larger than its number of level switches in the excitation: warn when
//!   **switches < 2n**. And the number of excitation samples N should give about ten samples
//!   per estimated parameter (d = na + nb + nc = 3n): warn when **N < 10·3n**.
//! * **Actuator range** (lo, hi): warn for each of `low`, `high`, `warmup_level` outside
//!   [lo, hi]; the actuator would saturate and the levels actually applied would differ.
//! * **MLS periods**: warn when an MLS design is not a whole number of periods (its balance and
//!   flat spectrum hold only over whole periods).

use std::fmt;

use super::prbs::{DesignError, PrbsDesign, PrbsKind};

/// What [`check_design`] knows about the plant and the model to identify.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CheckParams {
    /// Dominant time scale T of the plant in s (first-mode period, or 2π·τ).
    pub timescale_s: Option<f64>,
    /// Model order n to identify (na = nb = nc = n).
    pub model_order: Option<usize>,
    /// Actuator input range (lo, hi).
    pub input_range: Option<(f64, f64)>,
}

/// Lower limit of hold / T.
pub const HOLD_MIN_RATIO: f64 = 1.0 / 20.0;
/// Upper limit of hold / T.
pub const HOLD_MAX_RATIO: f64 = 0.75;
/// Excitation samples required per estimated parameter.
pub const SAMPLES_PER_PARAMETER: usize = 10;

/// A warning about a design.
#[derive(Debug, Clone, PartialEq)]
pub enum DesignWarning {
    /// The hold time is long for the plant's dominant time scale.
    HoldTooLong {
        /// Hold / clock period in s.
        hold: f64,
        /// Dominant time scale T in s.
        timescale: f64,
        /// The largest hold that does not warn (0.75·T).
        limit: f64,
    },
    /// The hold time is short for the plant's dominant time scale.
    HoldTooShort {
        /// Hold / clock period in s.
        hold: f64,
        /// Dominant time scale T in s.
        timescale: f64,
        /// The smallest hold that does not warn (T/20).
        limit: f64,
    },
    /// Too few level switches to excite a model of this order.
    TooFewSwitches {
        /// Switches in the excitation.
        switches: usize,
        /// Switches needed (2n).
        needed: usize,
        /// Model order n.
        order: usize,
    },
    /// Too few excitation samples for the number of parameters.
    TooFewSamples {
        /// Samples after the warm-up.
        samples: usize,
        /// Samples needed (10·3n).
        needed: usize,
        /// Model order n.
        order: usize,
    },
    /// A level lies outside the actuator's range.
    LevelOutOfRange {
        /// `low`, `high` or `warmup_level`.
        field: &'static str,
        /// The level.
        value: f64,
        /// Actuator minimum.
        min: f64,
        /// Actuator maximum.
        max: f64,
    },
    /// An MLS design that is not a whole number of periods.
    PartialMlsPeriod {
        /// Duration / period.
        periods: f64,
        /// One period in s.
        period_s: f64,
    },
}

impl fmt::Display for DesignWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::HoldTooLong {
                hold,
                timescale,
                limit,
            } => write!(
                f,
                "hold {hold} s is long for the plant's dominant time scale {timescale:.4} s (at most {limit:.4} s advised): \
                 the dominant mode lies near or beyond the first spectral null at {:.3} Hz",
                1.0 / hold
            ),
            Self::HoldTooShort {
                hold,
                timescale,
                limit,
            } => write!(
                f,
                "hold {hold} s is short for the plant's dominant time scale {timescale:.4} s (at least {limit:.4} s advised): \
                 most input power lies far above the plant's dynamics"
            ),
            Self::TooFewSwitches {
                switches,
                needed,
                order,
            } => write!(
                f,
                "the sequence switches level {switches} times; a model of order {order} needs at least {needed} \
                 (persistence of excitation): lengthen the duration or shorten the hold"
            ),
            Self::TooFewSamples {
                samples,
                needed,
                order,
            } => write!(
                f,
                "the excitation has {samples} samples; a model of order {order} ({} parameters) needs at least {needed}",
                3 * order
            ),
            Self::LevelOutOfRange {
                field,
                value,
                min,
                max,
            } => write!(
                f,
                "`{field}` = {value} is outside the actuator range [{min}, {max}]: the applied input will saturate"
            ),
            Self::PartialMlsPeriod { periods, period_s } => write!(
                f,
                "the MLS duration is {periods:.3} periods of {period_s} s; balance and a flat spectrum need whole periods"
            ),
        }
    }
}

/// Check a design against what is known about the plant (see the module docs for the rules).
///
/// ```
/// use softpid::experiment::{CheckParams, PrbsDesign, check_design};
/// let params = CheckParams {
///     timescale_s: Some(0.16),   // the finger's first mode, 6.25 Hz
///     model_order: Some(10),
///     input_range: Some((0.0, 40.0)),
/// };
/// assert!(check_design(&PrbsDesign::default(), &params).unwrap().is_empty());
///
/// let slow = PrbsDesign { hold: 0.5, ..PrbsDesign::default() };
/// let w = check_design(&slow, &params).unwrap();
/// assert!(w[0].to_string().starts_with("hold 0.5 s is long"));
/// ```
pub fn check_design(
    design: &PrbsDesign,
    params: &CheckParams,
) -> Result<Vec<DesignWarning>, DesignError> {
    design.validate()?;
    let mut w = Vec::new();
    if let Some(t) = params.timescale_s.filter(|t| t.is_finite() && *t > 0.0) {
        let (lo, hi) = (HOLD_MIN_RATIO * t, HOLD_MAX_RATIO * t);
        if design.hold > hi * (1.0 + 1e-12) {
            w.push(DesignWarning::HoldTooLong {
                hold: design.hold,
                timescale: t,
                limit: hi,
            });
        } else if design.hold < lo * (1.0 - 1e-12) {
            w.push(DesignWarning::HoldTooShort {
                hold: design.hold,
                timescale: t,
                limit: lo,
            });
        }
    }
    if let Some(order) = params.model_order.filter(|&n| n > 0) {
        let stats = design.stats()?;
        let needed = 2 * order;
        if stats.switches < needed {
            w.push(DesignWarning::TooFewSwitches {
                switches: stats.switches,
                needed,
                order,
            });
        }
        let needed = SAMPLES_PER_PARAMETER * 3 * order;
        if stats.samples < needed {
            w.push(DesignWarning::TooFewSamples {
                samples: stats.samples,
                needed,
                order,
            });
        }
    }
    if let Some((min, max)) = params.input_range {
        let warm = design.warmup_samples()? > 0;
        for (field, value) in [
            ("low", design.low),
            ("high", design.high),
            ("warmup_level", design.warmup_level),
        ] {
            if field == "warmup_level" && !warm {
                continue;
            }
            if value < min || value > max {
                w.push(DesignWarning::LevelOutOfRange {
                    field,
                    value,
                    min,
                    max,
                });
            }
        }
    }
    if let (PrbsKind::Mls { .. }, Some(period_s)) = (design.kind, design.mls_period()) {
        let periods = design.duration / period_s;
        if (periods - periods.round()).abs() > 1e-9 * periods.max(1.0) || periods < 0.5 {
            w.push(DesignWarning::PartialMlsPeriod { periods, period_s });
        }
    }
    Ok(w)
}
