//! "Experiment": the PRBS design, where the data comes from, the stored dataset (u in
//! actuation units, y = ΔR in cm against t in s, warm-up marked) and the input spectrum
//! (Welch PSD in dB of units²/Hz against f in Hz; the session stores the dataset, not its
//! spectrum, so the spectrum is estimated here from the stored input).

use crate::experiment::welch;
use crate::report::ReportError;
use crate::report::document::{Block, figure, h, p, render_err};
use crate::report::figures::{Figure, Panel, Series};
use crate::report::text::fmt_num;
use crate::session::{DataSource, Session};

/// The experiment section.
pub(crate) fn section(s: &Session, b: &mut Vec<Block>) -> Result<(), ReportError> {
    h(b, "Experiment");
    let d = &s.experiment.design;
    let src = match &s.experiment.source {
        DataSource::Generated => "simulated on the session's finger".to_string(),
        DataSource::External { plant } => format!("measured on the external plant {plant}"),
        DataSource::Imported { path, held_before } => format!(
            "imported from {path}{}",
            if *held_before {
                " (input held before the sample, shifted on import)"
            } else {
                ""
            }
        ),
    };
    p(b, format!("Design: {}. Data {src}.", d.describe()));
    let Some(ds) = &s.experiment.dataset else {
        p(b, "The experiment has not run yet in this session.");
        return Ok(());
    };
    let w = ds.warmup;
    p(
        b,
        format!(
            "{} samples at ts = {} s ({} s), of which the first {w} (warm-up) are excluded from identification.",
            ds.len(),
            fmt_num(ds.ts),
            fmt_num(ds.len() as f64 * ds.ts)
        ),
    );
    let tw = ds.t.get(w).copied().unwrap_or(0.0);
    let mut pu = Panel::new("time t (s)", "input u (actuation units)").with(Series::line(
        "u",
        ds.t.iter().copied().zip(ds.u.iter().copied()).collect(),
        0,
    ));
    pu.vlines.push((tw, 5));
    let mut py = Panel::new("time t (s)", "output ΔR (cm)").with(Series::line(
        "y = ΔR",
        ds.t.iter().copied().zip(ds.y.iter().copied()).collect(),
        1,
    ));
    py.vlines.push((tw, 5));
    figure(
        b,
        "fig-prbs.svg",
        "PRBS experiment: input u (top) and measured tip bending ΔR (bottom); the dashed line ends the warm-up.",
        &Figure {
            title: "PRBS input and output".into(),
            panels: vec![pu, py],
            width: 820,
            panel_height: 260,
            columns: 1,
        },
    )?;
    let sp = welch(&ds.u[w..], ds.ts, None).map_err(render_err)?;
    let floor = sp
        .power_db
        .iter()
        .copied()
        .filter(|v| *v > -290.0)
        .fold(f64::INFINITY, f64::min);
    let pts: Vec<(f64, f64)> = sp
        .freq_hz
        .iter()
        .zip(&sp.power_db)
        .map(|(f, v)| (*f, v.max(floor)))
        .collect();
    figure(
        b,
        "fig-spectrum.svg",
        &format!(
            "Input spectrum after the warm-up (Welch, Hann window, {} segments of {} samples).",
            sp.segments, sp.segment_len
        ),
        &Figure {
            title: "Input power spectral density".into(),
            panels: vec![
                Panel::new("frequency f (Hz)", "PSD of u (dB, units²/Hz)")
                    .with(Series::line("u", pts, 0)),
            ],
            width: 820,
            panel_height: 300,
            columns: 1,
        },
    )?;
    Ok(())
}
