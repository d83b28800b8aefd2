//! How numbers and polynomials read in the report: six significant decimals with trailing
//! zeros trimmed, scientific notation outside 10⁻⁴ ≤ |v| < 10⁶, `—` for an absent or
//! non-finite value; polynomials in z (highest power first) and in q⁻¹ (ascending delay)
//! with true minus signs. For tables and sentences with a chosen precision: [`fmt_fixed`]
//! (d decimals, e.g. AIC to 0.1) and [`fmt_sig`] (n significant digits, e.g. 0.00040 cm),
//! and [`fmt_sci`] (n significant digits in scientific notation, e.g. FPE), all with a true
//! minus sign (U+2212).

use std::fmt::Write as _;

/// A number as shown in tables and sentences.
pub(crate) fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{v:.4e}")
    } else {
        format!("{v:.6}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

/// An optional number (`—` when absent).
pub(crate) fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("—".into(), fmt_num)
}

/// A polynomial in z (ascending coefficients) as text, highest power first.
pub(crate) fn poly_z(c: &[f64]) -> String {
    let mut s = String::new();
    for (k, &a) in c.iter().enumerate().rev() {
        if a == 0.0 {
            continue;
        }
        let sign = match (s.is_empty(), a < 0.0) {
            (true, true) => "−",
            (true, false) => "",
            (false, true) => " − ",
            (false, false) => " + ",
        };
        let mag = fmt_num(a.abs());
        let term = match k {
            0 => mag,
            1 => format!("{mag}·z"),
            _ => format!("{mag}·z^{k}"),
        };
        s.push_str(sign);
        s.push_str(&term);
    }
    if s.is_empty() { "0".into() } else { s }
}

/// A polynomial in q⁻¹ as text.
pub(crate) fn poly_q(c: &[f64], shift: usize) -> String {
    let mut s = String::new();
    for (j, &a) in c.iter().enumerate() {
        if a == 0.0 {
            continue;
        }
        let k = j + shift;
        let mag = fmt_num(a.abs());
        if s.is_empty() {
            if a < 0.0 {
                s.push('−');
            }
        } else {
            s.push_str(if a < 0.0 { " − " } else { " + " });
        }
        match k {
            0 => s.push_str(&mag),
            1 => {
                let _ = write!(s, "{mag}·q⁻¹");
            }
            _ => {
                let _ = write!(s, "{mag}·q^-{k}");
            }
        }
    }
    if s.is_empty() { "0".into() } else { s }
}

/// `v` with `d` decimals and a true minus sign (`—` when not finite): `fmt_fixed(-5355.08, 1)`
/// is "−5355.1".
pub(crate) fn fmt_fixed(v: f64, d: usize) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let s = format!("{:.*}", d, v.abs());
    // −0.0 and values that round to zero read without a sign.
    if v < 0.0 && s.bytes().any(|c| (b'1'..=b'9').contains(&c)) {
        format!("−{s}")
    } else {
        s
    }
}

/// `v` with `n` ≥ 1 significant digits, trailing zeros kept (0.0004 → "0.00040" with n = 2),
/// scientific notation ("6.56e−5") below 10⁻⁴ and from 10⁶, a true minus sign; `—` when not
/// finite.
pub(crate) fn fmt_sig(v: f64, n: usize) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let n = n.max(1);
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    let sign = if v < 0.0 { "−" } else { "" };
    if !(1e-4..1e6).contains(&a) {
        let s = format!("{:.*e}", n - 1, a).replace("e-", "e−");
        return format!("{sign}{s}");
    }
    // Decimals so that n significant digits show (after rounding, which may add a digit).
    let mag = a.log10().floor() as i32;
    let mut d = (n as i32 - 1 - mag).max(0) as usize;
    let r = format!("{:.*}", d, a);
    if let Ok(x) = r.parse::<f64>()
        && x != 0.0
        && (x.log10().floor() as i32) > mag
        && d > 0
    {
        d -= 1;
    }
    format!("{sign}{:.*}", d, a)
}

/// `v` in scientific notation with `n` ≥ 1 significant digits and true minus signs
/// (6.5633e-5 → "6.56e−5" with n = 3); `—` when not finite.
pub(crate) fn fmt_sci(v: f64, n: usize) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let s = format!("{:.*e}", n.max(1) - 1, v.abs()).replace("e-", "e−");
    if v < 0.0 { format!("−{s}") } else { s }
}
