//! How numbers and polynomials read in the report: six significant decimals with trailing
//! zeros trimmed, scientific notation outside 10⁻⁴ ≤ |v| < 10⁶, `—` for an absent or
//! non-finite value; polynomials in z (highest power first) and in q⁻¹ (ascending delay)
//! with true minus signs.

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
