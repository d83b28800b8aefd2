//! The report's sections, one file each, in the order they appear: [`overview`] (with the
//! [`verdict`] after its first paragraph), [`finger`], [`experiment`], [`identification`], [`selection`], [`controller`],
//! [`simulation`]. Each appends the [`Block`](crate::report::Block)s of its step to the document and renders what
//! the session holds; a step that has not run gets a sentence saying so.
//!
//! Shared here: the Bode panels (ω in rad/s on a log axis up to the Nyquist frequency π/Ts,
//! magnitude in dB, phase in degrees unwrapped).

use crate::control::Tf;
use crate::report::figures::{Panel, Series};

pub(crate) mod controller;
pub(crate) mod experiment;
pub(crate) mod finger;
pub(crate) mod identification;
pub(crate) mod overview;
pub(crate) mod selection;
pub(crate) mod simulation;
pub(crate) mod verdict;

fn log_grid(w0: f64, w1: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| w0 * (w1 / w0).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// Magnitude and phase panels of the transfer functions `tfs` (sample time `ts`).
pub(crate) fn bode_panels(tfs: &[(&str, &Tf)], ts: f64) -> Vec<Panel> {
    let wn = std::f64::consts::PI / ts;
    let ws = log_grid(wn * 1e-3, wn * 0.999, 400);
    let mut mag = Panel::new("frequency ω (rad/s)", "magnitude (dB)");
    let mut ph = Panel::new("frequency ω (rad/s)", "phase (deg)");
    mag.x_log = true;
    ph.x_log = true;
    for (i, (name, g)) in tfs.iter().enumerate() {
        let mut m = Vec::new();
        let mut phase = Vec::new();
        let mut prev: Option<f64> = None;
        for &w in &ws {
            let v = g.freq_response(w);
            m.push((w.log10(), 20.0 * v.norm().log10()));
            let mut a = v.arg().to_degrees();
            if let Some(pv) = prev {
                while a - pv > 180.0 {
                    a -= 360.0;
                }
                while a - pv < -180.0 {
                    a += 360.0;
                }
            }
            prev = Some(a);
            phase.push((w.log10(), a));
        }
        mag.series.push(Series::line(name, m, i));
        ph.series.push(Series::line(name, phase, i));
    }
    mag.hlines.push((0.0, 5));
    ph.hlines.push((-180.0, 5));
    vec![mag, ph]
}
