//! What a finger with an input range can reach: the reachable ΔR band at its operating point,
//! and the scenarios laid inside it (docs/architecture.md §3.12).
//!
//! **Static map.** m(u) is the frictionless rest ΔR (cm) at the constant input u (actuation
//! units): for the finger, the static equilibrium of the chain ([`crate::plant::chain`]);
//! strictly monotone for a finger whose input bends it (increasing for a positive actuation
//! gain). It is evaluated at any u, also beyond the range, so the input a reference would
//! need can be named.
//!
//! **Band.** With the actuator range [u_min, u_max] and a margin μ = [`RANGE_MARGIN`]·(u_max −
//! u_min) kept free for the feedback (the Coulomb friction each flip must climb, the
//! correction of errors, the plant cases), the inputs a reference may need are
//! [u_min + μ, u_max − μ] and the reachable band is their image [r_lo, r_hi] (the least and
//! largest of the map at [`BAND_SAMPLES`] + 1 evenly spaced inputs: the ends for a monotone map). μ is 5 % of the
//! range (2 units of 0–40): the thesis ramp on the SoMo finger at u₀ = 27.5 needs u = 37.6 at
//! its top (38.0 with the friction), so a 10 % margin would refuse the thesis's own scenario,
//! while 5 % still covers twice the finger's friction bound (0.8 units).
//!
//! **Input needed.** u(r) = m⁻¹(r) by bisection on the map, on a bracket that starts at the
//! range and widens by the range's width (at most [`MAX_WIDENINGS`] times) until it holds r;
//! `None` when no input gives r (a map that saturates).
//!
//! **Steps** ([`lay_step`]): a step of h from r is kept when r + h is in the band, laid
//! toward the reachable side (−h) when only r − h is, and is *beyond the actuator range*
//! otherwise (not run, and not counted as a failure of the controller).
//!
//! **References** ([`check_span`]): a reference whose span [r_a, r_b] leaves the band is
//! refused ([`Unreachable`]), with the input it would need and the operating input that
//! would centre it ([`centring_u0`]): the u₀ for which the inputs at the span's ends,
//! m⁻¹(m(u₀) + a) and m⁻¹(m(u₀) + b) (a, b relative to the rest ΔR m(u₀)), lie symmetric
//! about the middle of the range, by bisection on u₀ over the range.

use serde::{Deserialize, Serialize};

use super::SimError;

/// Share of the input range kept free for the feedback at either end (see the module header).
pub const RANGE_MARGIN: f64 = 0.05;

/// Intervals of the inputs allowed on which the map is sampled for the band.
pub const BAND_SAMPLES: usize = 40;

/// How many times the bracket of [`input_for`] may widen by the range's width.
pub const MAX_WIDENINGS: usize = 8;

/// A static map u ↦ ΔR (cm), fallible (the finger's static solve can fail).
pub type StaticMap<'a> = dyn Fn(f64) -> Result<f64, SimError> + 'a;

/// The reachable ΔR band of an actuator range (see the module header).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Band {
    /// The actuator's input range (u_min, u_max).
    pub range: (f64, f64),
    /// The margin μ at either end, input units.
    pub margin: f64,
    /// Lowest reachable ΔR, cm (the map at one end of the inputs allowed).
    pub r_lo: f64,
    /// Highest reachable ΔR, cm.
    pub r_hi: f64,
}

impl Band {
    /// The inputs a reference may need: [u_min + μ, u_max − μ].
    pub fn inputs(&self) -> (f64, f64) {
        (self.range.0 + self.margin, self.range.1 - self.margin)
    }

    /// ΔR `r` (cm) lies in the band (to 1e-9 cm).
    pub fn contains(&self, r: f64) -> bool {
        r >= self.r_lo - 1e-9 && r <= self.r_hi + 1e-9
    }

    /// The range in words: "0–40".
    pub fn range_text(&self) -> String {
        range_text(self.range)
    }

    /// The band in words: "reachable ΔR 0.092 to 1.790 cm at u 2–38".
    pub fn describe(&self) -> String {
        let (a, b) = self.inputs();
        format!(
            "reachable ΔR {} to {} cm at u {}–{}",
            cm(self.r_lo),
            cm(self.r_hi),
            short(a),
            short(b)
        )
    }
}

/// A ΔR in cm to 3 decimals with a true minus sign: "1.791", "−0.010".
pub fn cm(v: f64) -> String {
    let s = format!("{:.3}", v.abs());
    if v < 0.0 && s != "0.000" {
        format!("−{s}")
    } else {
        s
    }
}

/// A signed height with a true minus sign: "+0.25", "−0.25".
pub fn signed(h: f64) -> String {
    let s = short(h.abs());
    if h < 0.0 {
        format!("−{s}")
    } else {
        format!("+{s}")
    }
}

/// A number as short as it reads exactly to 0.01: `40`, `37.5`, `2.25`.
pub fn short(v: f64) -> String {
    let s = format!("{v:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// An input range in words: "0–40".
pub fn range_text((lo, hi): (f64, f64)) -> String {
    format!("{}–{}", short(lo), short(hi))
}

/// The band of `range` with the margin `margin_share`·(u_max − u_min) on `map`.
pub fn band(range: (f64, f64), margin_share: f64, map: &StaticMap<'_>) -> Result<Band, SimError> {
    let (lo, hi) = range;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(SimError::BadParameter(super::BadValue::new(
            "actuation.u_min",
            format!("the input range must be finite with u_min < u_max, found {lo}–{hi}"),
        )));
    }
    let margin = (margin_share.clamp(0.0, 0.45)) * (hi - lo);
    let (a, b) = (lo + margin, hi - margin);
    // The image of [a, b] under the continuous map is [min m, max m]: sampled, so a map that
    // is not monotone over a wide range (a finger folding past half a turn) is still right.
    let (mut r_lo, mut r_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..=BAND_SAMPLES {
        let r = map(a + (b - a) * i as f64 / BAND_SAMPLES as f64)?;
        r_lo = r_lo.min(r);
        r_hi = r_hi.max(r);
    }
    Ok(Band {
        range,
        margin,
        r_lo,
        r_hi,
    })
}

/// The input u with m(u) = r (see the module header); `None` when no input up to
/// [`MAX_WIDENINGS`] range widths beyond the range gives it.
pub fn input_for(map: &StaticMap<'_>, r: f64, range: (f64, f64)) -> Result<Option<f64>, SimError> {
    let w = range.1 - range.0;
    let (mut a, mut b) = range;
    let (mut fa, mut fb) = (map(a)? - r, map(b)? - r);
    let mut n = 0;
    while fa * fb > 0.0 {
        if n == MAX_WIDENINGS {
            return Ok(None);
        }
        n += 1;
        // Widen toward the side where r lies (the map is monotone).
        let rising = fb > fa;
        if (fa > 0.0) == rising {
            a -= w;
            fa = map(a)? - r;
        } else {
            b += w;
            fb = map(b)? - r;
        }
    }
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        let fm = map(m)? - r;
        // 1e-4 of the range's width: the needed input is reported to 0.1 units.
        if fm == 0.0 || (b - a) < 1e-4 * w {
            return Ok(Some(m));
        }
        if (fm > 0.0) == (fa > 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    Ok(Some(0.5 * (a + b)))
}

/// How a step was laid inside the band ([`lay_step`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Laid {
    /// Run as asked.
    Kept {
        /// Step height, cm.
        height: f64,
    },
    /// The step asked for leaves the band: run the other way.
    Flipped {
        /// The height asked for, cm.
        wanted: f64,
        /// The height run (−wanted), cm.
        height: f64,
        /// The input the step asked for needs (`None`: no input gives it).
        needs_u: Option<f64>,
    },
    /// Neither way fits: not run.
    Beyond {
        /// The height asked for, cm.
        wanted: f64,
        /// The input it needs (`None`: no input gives it).
        needs_u: Option<f64>,
    },
}

impl Laid {
    /// The height run, cm (`None`: beyond the range, not run).
    pub fn height(&self) -> Option<f64> {
        match *self {
            Laid::Kept { height } | Laid::Flipped { height, .. } => Some(height),
            Laid::Beyond { .. } => None,
        }
    }

    /// Why the step is not as asked, in words (`None` when kept): "the +0.25 cm step from the
    /// ramp's top needs u ≈ 42.7, beyond the range 0–40: laid down to −0.25 cm".
    pub fn note(&self, what: &str, band: &Band) -> Option<String> {
        let needs = |u: Option<f64>| match u {
            Some(u) => format!("needs u ≈ {u:.1}"),
            None => "needs more than any input gives".to_string(),
        };
        match *self {
            Laid::Kept { .. } => None,
            Laid::Flipped {
                wanted,
                height,
                needs_u,
            } => Some(format!(
                "the {} cm step {what} {}, beyond the reach of the range {} ({}): laid {} to {} cm",
                signed(wanted),
                needs(needs_u),
                band.range_text(),
                band.describe(),
                if height < 0.0 { "down" } else { "up" },
                signed(height)
            )),
            Laid::Beyond { wanted, needs_u } => Some(format!(
                "the {} cm step {what}: beyond the actuator range: {}, range {} (either way leaves {}); not run, not counted against the controller",
                signed(wanted),
                needs(needs_u),
                band.range_text(),
                band.describe()
            )),
        }
    }
}

/// Lay a step of `height` cm from ΔR `from` inside `band` (see the module header).
pub fn lay_step(
    band: &Band,
    map: &StaticMap<'_>,
    from: f64,
    height: f64,
) -> Result<Laid, SimError> {
    if band.contains(from + height) {
        return Ok(Laid::Kept { height });
    }
    let needs_u = input_for(map, from + height, band.range)?;
    if band.contains(from - height) {
        Ok(Laid::Flipped {
            wanted: height,
            height: -height,
            needs_u,
        })
    } else {
        Ok(Laid::Beyond {
            wanted: height,
            needs_u,
        })
    }
}

/// A reference that leaves the band ([`check_span`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unreachable {
    /// What was checked ("the thesis ramp from u₀ = 27.5").
    pub what: String,
    /// The ΔR outside the band that is furthest from it, cm.
    pub r: f64,
    /// The input it needs (`None`: no input gives it).
    pub needs_u: Option<f64>,
    /// The band.
    pub band: Band,
    /// The operating input that centres the reference in the range (`None`: it is wider than
    /// the band).
    pub centre_u0: Option<f64>,
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let needs = match self.needs_u {
            Some(u) => format!("needs u ≈ {u:.1}"),
            None => "needs more than any input gives".to_string(),
        };
        write!(
            f,
            "{} reaches ΔR {} cm: beyond the actuator range: {needs}, range {} ({})",
            self.what,
            cm(self.r),
            self.band.range_text(),
            self.band.describe()
        )?;
        match self.centre_u0 {
            Some(u) => write!(
                f,
                "; the operating point u₀ = {u:.1} centres it (--u0 {u:.1})"
            ),
            None => write!(
                f,
                "; it is wider than the reachable band at any operating point"
            ),
        }
    }
}

/// Check that the reference span [r0 + a, r0 + b] (a ≤ b relative to the rest ΔR r0 =
/// m(u₀)) lies in `band`; `what` names it in the refusal.
pub fn check_span(
    band: &Band,
    map: &StaticMap<'_>,
    what: &str,
    r0: f64,
    (a, b): (f64, f64),
) -> Result<Result<(), Unreachable>, SimError> {
    let (lo, hi) = (r0 + a, r0 + b);
    if band.contains(lo) && band.contains(hi) {
        return Ok(Ok(()));
    }
    let r = if (band.r_lo - lo) > (hi - band.r_hi) {
        lo
    } else {
        hi
    };
    Ok(Err(Unreachable {
        what: what.to_string(),
        r,
        needs_u: input_for(map, r, band.range)?,
        band: *band,
        centre_u0: centring_u0(band, map, (a, b))?,
    }))
}

/// The operating input that centres the span (a, b) relative to its rest ΔR in the range
/// (see the module header); `None` when the span is wider than the band, rounded to 0.1.
pub fn centring_u0(
    band: &Band,
    map: &StaticMap<'_>,
    (a, b): (f64, f64),
) -> Result<Option<f64>, SimError> {
    if b - a > band.r_hi - band.r_lo {
        return Ok(None);
    }
    let mid = 0.5 * (band.range.0 + band.range.1);
    // g(u0) = mean of the inputs at the span's ends − mid: increasing in u0 for a rising map.
    let g = |u0: f64| -> Result<Option<f64>, SimError> {
        let r0 = map(u0)?;
        let ua = input_for(map, r0 + a, band.range)?;
        let ub = input_for(map, r0 + b, band.range)?;
        Ok(ua.zip(ub).map(|(x, y)| 0.5 * (x + y) - mid))
    };
    let (mut lo, mut hi) = band.range;
    let (Some(glo), Some(ghi)) = (g(lo)?, g(hi)?) else {
        return Ok(None);
    };
    if glo * ghi > 0.0 {
        return Ok(None);
    }
    let rising = ghi > glo;
    for _ in 0..50 {
        let m = 0.5 * (lo + hi);
        let Some(gm) = g(m)? else {
            return Ok(None);
        };
        if (gm > 0.0) == rising {
            hi = m;
        } else {
            lo = m;
        }
        if hi - lo < 1e-3 {
            break;
        }
    }
    Ok(Some((0.5 * (lo + hi) * 10.0).round() / 10.0))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn linear(u: f64) -> Result<f64, SimError> {
        Ok(0.05 * u)
    }

    #[test]
    fn band_of_a_linear_map_is_its_image_of_the_inputs_within_the_margin() {
        let b = band((0.0, 40.0), RANGE_MARGIN, &linear).unwrap();
        assert_eq!(b.inputs(), (2.0, 38.0));
        assert!((b.r_lo - 0.1).abs() < 1e-12 && (b.r_hi - 1.9).abs() < 1e-12);
    }

    #[test]
    fn input_for_inverts_a_linear_map_inside_and_beyond_the_range() {
        let u = input_for(&linear, 1.0, (0.0, 40.0)).unwrap().unwrap();
        assert!((u - 20.0).abs() < 0.01, "{u}");
        let u = input_for(&linear, 2.5, (0.0, 40.0)).unwrap().unwrap();
        assert!((u - 50.0).abs() < 0.01, "{u}");
    }

    #[test]
    fn a_step_that_leaves_the_band_is_flipped_and_one_that_cannot_fit_is_beyond() {
        let b = band((0.0, 40.0), RANGE_MARGIN, &linear).unwrap();
        assert_eq!(
            lay_step(&b, &linear, 1.0, 0.25).unwrap(),
            Laid::Kept { height: 0.25 }
        );
        let l = lay_step(&b, &linear, 1.8, 0.25).unwrap();
        assert_eq!(l.height(), Some(-0.25));
        let Laid::Flipped { needs_u, .. } = l else {
            panic!("{l:?}")
        };
        assert!((needs_u.unwrap() - 41.0).abs() < 0.01);
        let narrow = Band {
            r_lo: 0.9,
            r_hi: 1.1,
            ..b
        };
        assert_eq!(
            lay_step(&narrow, &linear, 1.0, 0.25).unwrap().height(),
            None
        );
    }

    #[test]
    fn centring_puts_the_span_in_the_middle_of_the_range() {
        let b = band((0.0, 40.0), RANGE_MARGIN, &linear).unwrap();
        // A 0.5 cm ramp needs 10 units: centred from u0 = 15 to 25.
        let u0 = centring_u0(&b, &linear, (0.0, 0.5)).unwrap().unwrap();
        assert!((u0 - 15.0).abs() < 0.06, "{u0}");
        // Wider than the band: no operating point fits it.
        assert_eq!(centring_u0(&b, &linear, (0.0, 2.0)).unwrap(), None);
    }
}
