//! Reports: a session rendered as `report.html` (self-contained: inline SVG and CSS, no
//! network), `report.md` with the same content, one SVG file per figure, and the controller
//! as ready-to-paste C (`softpid_controller.c`).
//!
//! The report is built once as a list of [`Block`]s (headings, paragraphs, tables, figures,
//! code) and written in both formats from that list, so HTML and Markdown say the same.
//! Every figure has axis titles with units and a caption. Steps that have not run yet in the
//! session get a sentence saying so instead of their section's figures.
//!
//! Units: t in s, u in actuation units, y = ΔR in cm, ω in rad/s, f in Hz, magnitudes in dB,
//! phases in degrees.
//!
//! ```no_run
//! let s = softpid::session::Session::default_scenario();
//! softpid::report::write_report(&s, std::path::Path::new("out")).unwrap();
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::control::design::analyse;
use crate::control::rlocus::{AdaptiveOptions, LocusProblem};
use crate::control::{C64, Pid, Tf};
use crate::experiment::welch;
use crate::ident::order_table::{NcMode, OrderTable, Stat};
use crate::ident::validation;
use crate::session::{AdoptionKind, DataSource, Session, TuningMethod};
use crate::sim::{CandidateResult, RunMetrics};

pub mod ccode;
pub mod figures;

use figures::{Figure, Panel, Series, Style};

/// Errors writing a report.
#[derive(Debug, Error)]
pub enum ReportError {
    /// The session is invalid (names the field).
    #[error(transparent)]
    Session(#[from] crate::session::SessionError),
    /// Writing a file failed.
    #[error("cannot write {file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A figure or a computation failed.
    #[error("cannot render the report: {0}")]
    Render(String),
}

/// One element of the report.
#[derive(Debug, Clone)]
pub enum Block {
    /// A section heading (level 2, or 3 with `sub`).
    Heading {
        /// Text.
        text: String,
        /// Level-3 heading.
        sub: bool,
    },
    /// A paragraph of plain text.
    Para(String),
    /// A table; `marked` rows are highlighted (the recommended order).
    Table {
        /// Column titles.
        head: Vec<String>,
        /// Rows of cells.
        rows: Vec<Vec<String>>,
        /// Index of the highlighted row.
        marked: Option<usize>,
        /// Caption.
        caption: String,
    },
    /// A figure: SVG file name, caption and the SVG text.
    Figure {
        /// File name (`fig-prbs.svg`).
        file: String,
        /// Caption.
        caption: String,
        /// The SVG document.
        svg: String,
    },
    /// Preformatted text (equations, C code).
    Code {
        /// Language hint for Markdown (`c`, `text`).
        lang: String,
        /// The text.
        text: String,
    },
}

/// A rendered report.
#[derive(Debug, Clone)]
pub struct Report {
    /// Title.
    pub title: String,
    /// Content.
    pub blocks: Vec<Block>,
    /// The controller as C, when the session has a tuned controller.
    pub c_source: Option<String>,
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone)]
pub struct Written {
    /// `DIR/report.html`.
    pub html: PathBuf,
    /// `DIR/report.md`.
    pub markdown: PathBuf,
    /// The SVG figures.
    pub figures: Vec<PathBuf>,
    /// `DIR/softpid_controller.c`, when there is a controller.
    pub c_source: Option<PathBuf>,
}

fn fmt_num(v: f64) -> String {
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

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("—".into(), fmt_num)
}

/// A polynomial in z (ascending coefficients) as text, highest power first.
fn poly_z(c: &[f64]) -> String {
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
fn poly_q(c: &[f64], shift: usize) -> String {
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

fn figure(
    blocks: &mut Vec<Block>,
    file: &str,
    caption: &str,
    f: &Figure,
) -> Result<(), ReportError> {
    let svg = figures::render(f).map_err(ReportError::Render)?;
    blocks.push(Block::Figure {
        file: file.into(),
        caption: caption.into(),
        svg,
    });
    Ok(())
}

fn h(blocks: &mut Vec<Block>, text: &str) {
    blocks.push(Block::Heading {
        text: text.into(),
        sub: false,
    });
}

fn h3(blocks: &mut Vec<Block>, text: &str) {
    blocks.push(Block::Heading {
        text: text.into(),
        sub: true,
    });
}

fn p(blocks: &mut Vec<Block>, text: impl Into<String>) {
    blocks.push(Block::Para(text.into()));
}

fn table(
    blocks: &mut Vec<Block>,
    caption: &str,
    head: &[&str],
    rows: Vec<Vec<String>>,
    marked: Option<usize>,
) {
    blocks.push(Block::Table {
        head: head.iter().map(|s| s.to_string()).collect(),
        rows,
        marked,
        caption: caption.into(),
    });
}

fn render_err(e: impl std::fmt::Display) -> ReportError {
    ReportError::Render(e.to_string())
}

/// Build the report of a session (validated first).
pub fn render(s: &Session) -> Result<Report, ReportError> {
    s.validate()?;
    let mut b: Vec<Block> = Vec::new();
    let title = format!("softpid report — {}", s.name);
    p(
        &mut b,
        "From a soft robotic finger to a tuned discrete PID: the experiment, the identified model, the controller and its loop, as stored in the session file. Units: t in s, u in actuation units, y = ΔR (tip bending) in cm, ω in rad/s.",
    );
    table(
        &mut b,
        "Session",
        &["field", "value"],
        vec![
            vec!["name".into(), s.name.clone()],
            vec!["softpid version".into(), s.softpid_version.clone()],
            vec!["schema version".into(), s.schema_version.to_string()],
            vec![
                "created".into(),
                s.timestamps.created.clone().unwrap_or_else(|| "—".into()),
            ],
            vec![
                "modified".into(),
                s.timestamps.modified.clone().unwrap_or_else(|| "—".into()),
            ],
        ],
        None,
    );
    if !s.notes.trim().is_empty() {
        h3(&mut b, "Notes");
        p(&mut b, s.notes.clone());
    }
    finger_section(s, &mut b);
    experiment_section(s, &mut b)?;
    ident_section(s, &mut b)?;
    selection_section(s, &mut b);
    let c_source = controller_section(s, &mut b)?;
    simulation_section(s, &mut b)?;
    Ok(Report {
        title,
        blocks: b,
        c_source,
    })
}

fn finger_section(s: &Session, b: &mut Vec<Block>) {
    h(b, "Finger");
    let f = &s.finger.definition;
    p(
        b,
        format!(
            "{} — {} (definition {}, copied into the session).",
            f.name,
            if f.description.is_empty() {
                "no description"
            } else {
                &f.description
            },
            s.finger.source.as_deref().unwrap_or("built in")
        ),
    );
    let k = f.joints.stiffness.expand(f.links.count);
    let kmin = k.iter().copied().fold(f64::INFINITY, f64::min);
    let kmax = k.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    table(
        b,
        "Finger parameters (simulation units, world scale as given)",
        &["parameter", "value"],
        vec![
            vec!["links".into(), f.links.count.to_string()],
            vec!["link length".into(), fmt_num(f.links.length)],
            vec!["link mass (kg)".into(), fmt_num(f.links.mass)],
            vec![
                "joint stiffness".into(),
                if kmin == kmax {
                    fmt_num(kmin)
                } else {
                    format!("{} … {}", fmt_num(kmin), fmt_num(kmax))
                },
            ],
            vec!["actuation gain".into(), fmt_num(f.actuation.gain)],
            vec!["gravity".into(), fmt_num(f.environment.gravity)],
            vec!["world scale".into(), fmt_num(f.world_scale)],
            vec![
                "integrator / max sub-step (s)".into(),
                format!(
                    "{:?} / {}",
                    s.finger.sim.integrator,
                    fmt_num(s.finger.sim.max_step)
                ),
            ],
        ],
        None,
    );
}

fn experiment_section(s: &Session, b: &mut Vec<Block>) -> Result<(), ReportError> {
    h(b, "Experiment");
    let d = &s.experiment.design;
    let src = match &s.experiment.source {
        DataSource::Generated => "simulated on the session's finger".to_string(),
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
        },
    )?;
    Ok(())
}

fn log_grid(w0: f64, w1: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| w0 * (w1 / w0).powf(i as f64 / (n - 1) as f64))
        .collect()
}

fn bode_panels(tfs: &[(&str, &Tf)], ts: f64) -> Vec<Panel> {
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

fn ident_section(s: &Session, b: &mut Vec<Block>) -> Result<(), ReportError> {
    h(b, "Identification");
    let st = &s.identification.settings;
    p(
        b,
        format!(
            "{:?} models (nc {}) of orders {} to {}, delay {}, {} trial(s), {}, {} % of the record after the warm-up for estimation, the rest for validation; order {}.",
            st.structure,
            match st.nc_mode {
                NcMode::Equal => "= n",
                NcMode::One => "= 1",
            },
            st.min_order,
            st.max_order,
            st.nk
                .map_or("estimated from the data".to_string(), |k| format!(
                    "nk = {k}"
                )),
            st.trials,
            if st.detrend {
                "u and y detrended (means removed)"
            } else {
                "no detrending"
            },
            fmt_num(100.0 * st.estimation_fraction),
            st.order.map_or("as recommended".to_string(), |n| format!(
                "n = {n} chosen by the user"
            ))
        ),
    );
    match &s.identification.order_table {
        Some(t) => order_table_section(t, b)?,
        None => p(b, "The order table has not been computed in this session."),
    }
    let Some(m) = &s.identification.model else {
        p(b, "No model has been identified yet in this session.");
        return Ok(());
    };
    h3(b, "Chosen model");
    b.push(Block::Code {
        lang: "text".into(),
        text: format!(
            "{:?}  na = {}, nb = {}, nc = {}, nk = {}, ts = {} s, noise variance λ = {}\nA(q) = {}\nB(q) = {}\nC(q) = {}",
            m.structure,
            m.na(),
            m.nb(),
            m.nc(),
            m.nk,
            fmt_num(m.ts),
            fmt_num(m.noise_variance),
            poly_q(&m.a, 0),
            poly_q(&m.b, m.nk),
            poly_q(&m.c, 0)
        ),
    });
    let g = Tf::from_model(m).map_err(render_err)?;
    let poles = g.poles().map_err(render_err)?;
    let zeros = g.zeros().map_err(render_err)?;
    let pz = |v: &[C64]| v.iter().map(|z| (z.re, z.im)).collect::<Vec<_>>();
    let mut pzp = Panel::new("real part", "imaginary part")
        .with(figures::unit_circle(5))
        .with(Series::line("poles", pz(&poles), 1).styled(Style::Cross))
        .with(Series::line("zeros", pz(&zeros), 0).styled(Style::Circle));
    pzp.equal = true;
    figure(
        b,
        "fig-pzmap.svg",
        "Pole–zero map of the model G(z) = q⁻ⁿᵏB/A in the z-plane, with the unit circle (stability boundary).",
        &Figure {
            title: "Model poles and zeros".into(),
            panels: vec![pzp],
            width: 560,
            panel_height: 500,
        },
    )?;
    figure(
        b,
        "fig-bode.svg",
        "Bode plot of the model G(e^{jωTs}) up to the Nyquist frequency π/Ts.",
        &Figure {
            title: "Model frequency response".into(),
            panels: bode_panels(&[("G", &g)], m.ts),
            width: 820,
            panel_height: 260,
        },
    )?;
    if let Some(ds) = &s.experiment.dataset {
        // Residuals on the validation rows when there are any (fresh data), else on the
        // estimation rows.
        let (est, val) =
            crate::session::pipeline::split_rows(ds.len(), ds.warmup, st.estimation_fraction);
        let (range, which) = match val {
            Some(v) if v.len() > 30 => (v, "validation"),
            _ => (est, "estimation"),
        };
        let (r0, r1) = (range.start, range.end);
        let rep = validation::validate(m, ds, range).map_err(render_err)?;
        let acf = &rep.acf;
        let mut pa = Panel::new("lag τ (samples)", "residual autocorrelation r(τ)/r(0)").with(
            Series::line(
                "r(τ)/r(0)",
                acf.lags
                    .iter()
                    .zip(&acf.values)
                    .map(|(k, v)| (*k as f64, *v))
                    .collect(),
                0,
            )
            .styled(Style::Dot),
        );
        pa.hlines.push((acf.bound, 1));
        pa.hlines.push((-acf.bound, 1));
        pa.hlines.push((0.0, 5));
        figure(
            b,
            "fig-residual-acf.svg",
            &format!(
                "Autocorrelation of the one-step prediction residuals on the {which} rows {r0}..{r1}, with the 99 % bounds ±2.576/√N = ±{} of white noise; {} of {} lags outside; Ljung–Box Q = {} ({}).",
                fmt_num(acf.bound),
                acf.outside,
                acf.lags.len().saturating_sub(1),
                fmt_num(rep.whiteness.q),
                if rep.whiteness.white {
                    "white at 99 %"
                } else {
                    "not white at 99 %"
                }
            ),
            &Figure {
                title: "Residual autocorrelation".into(),
                panels: vec![pa],
                width: 820,
                panel_height: 300,
            },
        )?;
    }
    Ok(())
}

fn order_table_section(t: &OrderTable, b: &mut Vec<Block>) -> Result<(), ReportError> {
    h3(b, "Order table");
    let stat = |s: &Option<Stat>| s.map_or("—".to_string(), |v| fmt_num(v.mean));
    let marked = t
        .recommended
        .as_ref()
        .and_then(|r| t.rows.iter().position(|row| row.n == r.n));
    let rows: Vec<Vec<String>> = t
        .rows
        .iter()
        .map(|r| {
            vec![
                r.n.to_string(),
                format!("[{} {} {} {}]", r.na, r.nb, r.nc, r.nk),
                stat(&r.aic),
                stat(&r.bic),
                stat(&r.fpe),
                stat(&r.rmse),
                stat(&r.fit),
                stat(&r.val_fit),
                if r.stable { "yes".into() } else { "no".into() },
                r.cancellations.to_string(),
                if r.white { "yes".into() } else { "no".into() },
            ]
        })
        .collect();
    table(
        b,
        &format!(
            "{:?} orders over {} trial(s), estimation rows {}..{}{}, {}; the marked row is recommended",
            t.structure,
            t.trials,
            t.estimation.start,
            t.estimation.end,
            t.validation.as_ref().map_or(String::new(), |v| format!(
                ", validation rows {}..{}",
                v.start, v.end
            )),
            if t.detrend {
                "u and y detrended"
            } else {
                "not detrended"
            }
        ),
        &[
            "n",
            "[na nb nc nk]",
            "AIC",
            "BIC",
            "FPE",
            "RMSE (cm)",
            "fit %",
            "val. fit %",
            "stable",
            "cancellations",
            "white",
        ],
        rows,
        marked,
    );
    if let Some(r) = &t.recommended {
        p(b, format!("Recommended order n = {}: {}", r.n, r.reason));
    }
    let pick =
        |f: &dyn Fn(&crate::ident::order_table::OrderRow) -> Option<Stat>| -> Vec<(f64, f64)> {
            t.rows
                .iter()
                .filter_map(|r| f(r).map(|s| (r.n as f64, s.mean)))
                .collect()
        };
    let mut crit = Panel::new("order n", "criterion (N·ln V + penalty)")
        .with(Series::line("AIC", pick(&|r| r.aic), 0))
        .with(Series::line("BIC", pick(&|r| r.bic), 1))
        .with(Series::line("AIC", pick(&|r| r.aic), 0).styled(Style::Dot))
        .with(Series::line("", pick(&|r| r.bic), 1).styled(Style::Dot));
    crit.series[2].label.clear();
    let mut fit = Panel::new("order n", "simulation fit (%)")
        .with(Series::line("estimation", pick(&|r| r.fit), 2))
        .with(Series::line("validation", pick(&|r| r.val_fit), 3))
        .with(Series::line("", pick(&|r| r.fit), 2).styled(Style::Dot))
        .with(Series::line("", pick(&|r| r.val_fit), 3).styled(Style::Dot));
    if let Some(r) = &t.recommended {
        crit.vlines.push((r.n as f64, 5));
        fit.vlines.push((r.n as f64, 5));
    }
    figure(
        b,
        "fig-orders.svg",
        "Order table: information criteria (top) and simulation fit (bottom) against the order; the dashed line marks the recommended order.",
        &Figure {
            title: "Order selection".into(),
            panels: vec![crit, fit],
            width: 820,
            panel_height: 250,
        },
    )?;
    Ok(())
}

/// The verdict of a candidate's plant run in words, with its figures.
fn plant_verdict(c: &CandidateResult) -> String {
    let m = &c.metrics;
    let v = c.verdict();
    let hold = m.hold.map_or("no hold result".to_string(), |h| {
        if h.hunting {
            format!(
                "hunts at {:.2} Hz, {} cm peak-to-peak",
                h.freq_y_hz,
                fmt_num(h.ptp_y)
            )
        } else {
            format!("no hunting (hold peak-to-peak {} cm)", fmt_num(h.ptp_y))
        }
    });
    let step = if m.step_ok() {
        "survives the 0.25 cm step"
    } else {
        "fails the 0.25 cm step"
    };
    format!(
        "tracks the ramp at {} cm RMSE after the first flip; {hold}; {step}: {}",
        fmt_num(m.after_first_flip.rmse),
        if v.qualifies {
            "qualifies".to_string()
        } else {
            format!("not recommended ({})", v.text())
        }
    )
}

/// "Controller selection": the candidate table on the plant, the verdicts in words, which
/// controller the session carries and how it was chosen, the thesis ZN design beside it.
fn selection_section(s: &Session, b: &mut Vec<Block>) {
    h(b, "Controller selection");
    let Some(v) = &s.verification.result else {
        p(
            b,
            "The controller has not been verified on the plant in this session (no candidate table): the controller below is NOT VERIFIED.",
        );
        return;
    };
    let adopted = s.verification.adopted.as_ref();
    let chosen = adopted
        .and_then(|a| a.candidate)
        .and_then(|i| v.candidates.get(i));
    let how = match adopted.map(|a| a.kind) {
        Some(AdoptionKind::Recommended) => {
            "the recommended candidate: qualified on the plant, the lowest ramp RMSE after the first flip"
        }
        Some(AdoptionKind::ChosenByUser) => "chosen by the user from the table",
        Some(AdoptionKind::NoneQualified) => {
            "none qualified: the tuned design is kept, NOT VERIFIED"
        }
        None => "not adopted yet: the controller is the Tune step's own",
    };
    let mut verdict = match (chosen, adopted) {
        (Some(c), _) => format!(
            "Chosen controller: {} ({how}); {}.",
            c.candidate.name,
            plant_verdict(c)
        ),
        (None, Some(a)) => format!("Chosen controller: {} ({how}): {}.", a.name, a.verdict),
        (None, None) => format!("Chosen controller: {how}."),
    };
    if let Some(c) = chosen {
        let g = &c.candidate.config;
        verdict.push_str(&format!(
            " Gains kp = {}, ki = {}, kd = {} (exact), dead-band {} cm, {}.",
            g.kp,
            g.ki,
            g.kd,
            g.dead_band,
            if g.extra_integrator {
                "with the extra integrator"
            } else {
                "without the extra integrator"
            }
        ));
    }
    p(b, verdict);
    if let Some(zn) = v.thesis_zn() {
        p(
            b,
            format!(
                "The thesis design, {}: {}.",
                zn.candidate.name,
                plant_verdict(zn)
            ),
        );
    }
    p(
        b,
        format!(
            "Each candidate ran on the nonlinear finger (rest ΔR {} cm at u₀ = {}, static gain {} cm per unit): the thesis ramp (0.1 cm/s, flips every 5 s, 30 s), a 10 s hold and a 0.25 cm step. A candidate qualifies when its loop is stable on its design model and on the finger, it does not hunt in the hold, and it survives the step; the recommended one has the lowest ramp RMSE after the first flip.",
            fmt_num(v.rest_delta_r),
            fmt_num(s.simulation.settings.u0),
            fmt_num(v.static_gain)
        ),
    );
    let rows: Vec<Vec<String>> = v
        .candidates
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let m = &c.metrics;
            let mut mark = String::new();
            if v.recommended == Some(i) {
                mark.push('★');
            }
            if adopted.and_then(|a| a.candidate) == Some(i) {
                mark.push('✔');
            }
            vec![
                mark,
                c.candidate.name.clone(),
                c.candidate.model.clone(),
                fmt_num(m.after_first_flip.rmse),
                fmt_opt(m.hold_ptp()),
                m.hold
                    .filter(|h| h.hunting)
                    .map_or("—".into(), |h| format!("{:.2}", h.freq_y_hz)),
                if m.step_ok() {
                    "ok".into()
                } else {
                    "fails".into()
                },
                c.verdict().text(),
            ]
        })
        .collect();
    table(
        b,
        "Candidates on the plant (★ recommended, ✔ adopted)",
        &[
            "",
            "candidate",
            "design model",
            "ramp RMSE after 1st flip (cm)",
            "hold p-p (cm)",
            "hunting (Hz)",
            "step",
            "verdict",
        ],
        rows,
        None,
    );
    if !v.skipped.is_empty() {
        p(b, format!("Designs not made: {}.", v.skipped.join("; ")));
    }
}

fn controller_section(s: &Session, b: &mut Vec<Block>) -> Result<Option<String>, ReportError> {
    h(b, "Controller");
    let set = &s.controller.settings;
    let method = match &set.method {
        TuningMethod::Rule { rule } => format!("tuning rule {} on the ultimate point", rule.name()),
        TuningMethod::Optimise { ms_max } => format!(
            "optimiser (ramp RMSE subject to Ms ≤ {})",
            ms_max.map_or("the Ziegler–Nichols Ms".into(), fmt_num)
        ),
        TuningMethod::Manual { .. } => "gains entered by hand".into(),
    };
    p(
        b,
        format!(
            "Method: {method}; {}.",
            if set.extra_integrator {
                "with the extra integrator Ts/(z−1) (type-2 loop, zero ramp error)"
            } else {
                "without the extra integrator"
            }
        ),
    );
    let (Some(r), Some(m)) = (&s.controller.result, &s.identification.model) else {
        p(b, "The controller has not been tuned yet in this session.");
        return Ok(None);
    };
    let cfg = &r.pid;
    let pid = Pid::new(cfg.clone()).map_err(render_err)?;
    let c = pid.tf().map_err(render_err)?;
    let g = Tf::from_model(m).map_err(render_err)?;
    // The one analysis of the controller on its model (what Tune and `softpid tune` show).
    let ld = analyse(&g, cfg).map_err(render_err)?;
    let l = ld.open_loop.clone();
    let mut rows = vec![
        // Exact (shortest round-trip) gains: the numbers the C file and the session hold.
        vec!["kp".into(), format!("{}", cfg.kp)],
        vec!["ki (1/s)".into(), format!("{}", cfg.ki)],
        vec!["kd (s)".into(), format!("{}", cfg.kd)],
        vec![
            "integrator dead-band (cm)".into(),
            format!("{}", cfg.dead_band),
        ],
        vec!["ts (s)".into(), fmt_num(cfg.ts)],
    ];
    if let Some(u) = &r.ultimate {
        rows.push(vec!["ultimate gain ku".into(), fmt_num(u.ku)]);
        rows.push(vec!["ωu (rad/s)".into(), fmt_num(u.wu)]);
        rows.push(vec!["Pu (s)".into(), fmt_opt(u.pu)]);
    }
    table(
        b,
        "Gains and ultimate point",
        &["quantity", "value"],
        rows,
        None,
    );
    h3(b, "Transfer function and difference equation");
    let (bq, aq) = c.difference_equation().map_err(render_err)?;
    let mut de = String::from("u_k =");
    let mut first = true;
    let mut term = |coef: f64, name: String, de: &mut String| {
        if coef == 0.0 {
            return;
        }
        let sign = if coef < 0.0 {
            " − "
        } else if first {
            " "
        } else {
            " + "
        };
        let _ = write!(de, "{sign}{}·{name}", fmt_num(coef.abs()));
        first = false;
    };
    for (j, a) in aq.iter().enumerate().skip(1) {
        term(-a, format!("u_(k−{j})"), &mut de);
    }
    for (j, bb) in bq.iter().enumerate() {
        term(
            *bb,
            if j == 0 {
                "e_k".into()
            } else {
                format!("e_(k−{j})")
            },
            &mut de,
        );
    }
    b.push(Block::Code {
        lang: "text".into(),
        text: format!(
            "C(z) = ({}) / ({})\n\n{de}\n(e_k = r_k − y_k; before the output limits, anti-windup and dead-band)",
            poly_z(c.num().coeffs()),
            poly_z(c.den().coeffs())
        ),
    });
    h3(b, "Loop analysis");
    let an = &ld.analysis;
    let mg = &r.margins;
    table(
        b,
        "Loop L = C·G with negative unity feedback",
        &["quantity", "value"],
        vec![
            vec![
                "closed loop stable".into(),
                if r.stable { "yes".into() } else { "no".into() },
            ],
            vec!["loop type (integrators)".into(), r.loop_type.to_string()],
            vec!["ramp error at 0.1 cm/s (cm)".into(), fmt_opt(r.ramp_ess)],
            vec!["gain margin".into(), fmt_opt(mg.gm)],
            vec!["phase margin (deg)".into(), fmt_opt(mg.pm)],
            vec!["gain crossover ω (rad/s)".into(), fmt_opt(mg.wgc)],
            vec!["phase crossover ω (rad/s)".into(), fmt_opt(mg.wpc)],
            vec!["peak sensitivity Ms".into(), fmt_opt(mg.ms)],
        ],
        None,
    );
    table(
        b,
        "Closed-loop poles",
        &["z", "|z|", "ζ", "ωn (rad/s)"],
        an.poles
            .iter()
            .map(|q| {
                vec![
                    format!(
                        "{} {} {}j",
                        fmt_num(q.re),
                        if q.im < 0.0 { "−" } else { "+" },
                        fmt_num(q.im.abs())
                    ),
                    fmt_num(q.abs),
                    fmt_opt(q.zeta),
                    fmt_opt(q.wn),
                ]
            })
            .collect(),
        None,
    );
    // Root locus in the overall gain K (K = 1: the design).
    let lp = LocusProblem::of_loop(&l);
    let k_max = lp
        .stable_intervals()
        .ok()
        .and_then(|iv| {
            iv.iter()
                .filter_map(|v| v.hi)
                .fold(None, |m: Option<f64>, h| Some(m.map_or(h, |m| m.max(h))))
        })
        .map_or(4.0, |h| (2.0 * h).clamp(2.0, 100.0));
    let locus = lp
        .adaptive_locus(&AdaptiveOptions::up_to(k_max))
        .map_err(render_err)?;
    let mut rl = Panel::new("real part", "imaginary part").with(figures::unit_circle(5));
    for (i, br) in locus.branches.iter().enumerate() {
        let pts: Vec<(f64, f64)> = br.iter().map(|z| (z.re, z.im)).collect();
        rl.series.push(Series::line(
            if i == 0 {
                "locus, K from 0 to the limit"
            } else {
                ""
            },
            pts,
            0,
        ));
    }
    let opoles = l.poles().map_err(render_err)?;
    let ozeros = l.zeros().map_err(render_err)?;
    rl.series.push(
        Series::line(
            "open-loop poles",
            opoles.iter().map(|z| (z.re, z.im)).collect(),
            5,
        )
        .styled(Style::Cross),
    );
    rl.series.push(
        Series::line(
            "open-loop zeros",
            ozeros.iter().map(|z| (z.re, z.im)).collect(),
            5,
        )
        .styled(Style::Circle),
    );
    rl.series.push(
        Series::line(
            "chosen closed-loop poles (K = 1)",
            r.closed_loop_poles.iter().map(|q| (q[0], q[1])).collect(),
            1,
        )
        .styled(Style::Dot),
    );
    rl.equal = true;
    // Keep the view on the interesting region.
    rl.series
        .iter_mut()
        .for_each(|s| s.points.retain(|q| q.0.abs() <= 3.0 && q.1.abs() <= 3.0));
    figure(
        b,
        "fig-rlocus.svg",
        &format!(
            "Root locus of 1 + K·L(z) for the overall gain K from 0 to {} (K = 1 is the design), with the chosen closed-loop poles and the unit circle.",
            fmt_num(k_max)
        ),
        &Figure {
            title: "Root locus".into(),
            panels: vec![rl],
            width: 620,
            panel_height: 560,
        },
    )?;
    figure(
        b,
        "fig-loop-bode.svg",
        "Bode plot of the model G, the controller C and the loop L = C·G.",
        &Figure {
            title: "Loop frequency response".into(),
            panels: bode_panels(&[("G", &g), ("C", &c), ("L = C·G", &l)], m.ts),
            width: 820,
            panel_height: 260,
        },
    )?;
    if let Some(resp) = &ld.responses {
        let ts = m.ts;
        let ystep = &resp.step;
        let t = |k: usize| k as f64 * ts;
        let mut ps =
            Panel::new("time t (s)", "output y (cm per cm of reference)").with(Series::line(
                "y",
                ystep.iter().enumerate().map(|(k, v)| (t(k), *v)).collect(),
                0,
            ));
        ps.hlines.push((1.0, 5));
        figure(
            b,
            "fig-model-step.svg",
            "Closed-loop unit-step response on the model (linear, no limits).",
            &Figure {
                title: "Model step response".into(),
                panels: vec![ps],
                width: 820,
                panel_height: 300,
            },
        )?;
        let rr = &resp.ramp_r;
        let yr = &resp.ramp_y;
        let pr = Panel::new("time t (s)", "ΔR relative to the start (cm)")
            .with(
                Series::line(
                    "reference r",
                    rr.iter().enumerate().map(|(k, v)| (t(k), *v)).collect(),
                    5,
                )
                .styled(Style::Dashed),
            )
            .with(Series::line(
                "output y",
                yr.iter().enumerate().map(|(k, v)| (t(k), *v)).collect(),
                0,
            ));
        let pe = Panel::new("time t (s)", "error r − y (cm)").with(Series::line(
            "e",
            rr.iter()
                .zip(yr)
                .enumerate()
                .map(|(k, (a, y))| (t(k), a - y))
                .collect(),
            1,
        ));
        figure(
            b,
            "fig-model-ramp.svg",
            "Closed-loop tracking of the thesis ramp (0.1 cm/s, direction flips every 5 s) on the model: reference and output (top), error (bottom).",
            &Figure {
                title: "Model ramp response".into(),
                panels: vec![pr, pe],
                width: 820,
                panel_height: 260,
            },
        )?;
    } else {
        p(
            b,
            "The closed loop is unstable on the model: no step or ramp response is shown.",
        );
    }
    h3(b, "C implementation");
    p(
        b,
        "Ready to paste: the same difference equation, saturation and anti-windup as the simulated controller (softpid_controller.c next to this report). Call softpid_pid_step every SOFTPID_TS seconds.",
    );
    let mut src = ccode::c_source(cfg, &s.name);
    if let Some(a) = &s.verification.adopted
        && a.kind == AdoptionKind::NoneQualified
    {
        src = format!(
            "/* NOT VERIFIED on the plant: {}. This is the tuned design ({}), not a qualified controller. */\n{src}",
            a.verdict, a.name
        );
    }
    b.push(Block::Code {
        lang: "c".into(),
        text: src.clone(),
    });
    Ok(Some(src))
}

fn metrics_rows(m: &RunMetrics) -> Vec<String> {
    vec![
        if m.stable { "yes".into() } else { "no".into() },
        fmt_num(m.main.rmse),
        fmt_num(m.after_first_flip.rmse),
        fmt_num(m.main.iae),
        fmt_num(m.main.max_abs_error),
        fmt_num(m.main.control_effort),
        fmt_num(m.main.saturated_s),
        fmt_opt(m.hold_ptp()),
        if m.hunting() {
            "yes".into()
        } else {
            "no".into()
        },
        if m.step_ok() {
            "yes".into()
        } else {
            "no".into()
        },
    ]
}

const METRIC_HEAD: [&str; 10] = [
    "stable",
    "RMSE (cm)",
    "RMSE after 1st flip (cm)",
    "IAE (cm·s)",
    "max |e| (cm)",
    "control effort",
    "saturated (s)",
    "hold ptp (cm)",
    "hunting",
    "step ok",
];

fn simulation_section(s: &Session, b: &mut Vec<Block>) -> Result<(), ReportError> {
    h(b, "Closed loop on the finger");
    let Some(r) = &s.simulation.result else {
        p(
            b,
            "The closed loop has not been simulated on the finger yet in this session.",
        );
        return Ok(());
    };
    let set = &s.simulation.settings;
    p(
        b,
        format!(
            "The tuned controller on the nonlinear finger (bumpless start at rest at u₀ = {}, rest ΔR = {} cm, static gain {} cm per input unit): the thesis ramp (0.1 cm/s, direction flips every 5 s, 30 s), then a {} s hold and a {} cm step{}.",
            fmt_num(set.u0),
            fmt_num(r.rest_delta_r),
            fmt_num(r.static_gain),
            fmt_num(r.scenario.hold),
            r.scenario.step.map_or("—".into(), fmt_num),
            match &r.baseline {
                Some(_) => format!(
                    "; the baseline is Ziegler–Nichols PI on an ARX({},{}) model (type-1 loop, nonzero ramp error)",
                    set.baseline_arx.map_or(0, |o| o.0),
                    set.baseline_arx.map_or(0, |o| o.1)
                ),
                None => String::new(),
            }
        ),
    );
    let mut rows = vec![{
        let mut v = vec!["controller".to_string()];
        v.extend(metrics_rows(&r.controller.metrics));
        v
    }];
    if let Some(bl) = &r.baseline {
        let mut v = vec![format!(
            "baseline (kp = {}, ki = {})",
            fmt_num(bl.pid.kp),
            fmt_num(bl.pid.ki)
        )];
        v.extend(metrics_rows(&bl.evaluation.metrics));
        rows.push(v);
    }
    let mut head = vec!["run"];
    head.extend(METRIC_HEAD);
    table(
        b,
        "Tracking metrics on the finger (ramp window; hold and step checks)",
        &head,
        rows,
        None,
    );
    let win = r.scenario.windows(r.controller.trace.ts);
    let pick = |tr: &crate::sim::Trace,
                (a, z): (usize, usize),
                f: &dyn Fn(&crate::sim::Sample) -> f64|
     -> Vec<(f64, f64)> {
        tr.samples
            .get(a.min(tr.samples.len())..z.min(tr.samples.len()))
            .unwrap_or(&[])
            .iter()
            .map(|q| (q.t, f(q)))
            .collect()
    };
    let panels = |w: (usize, usize)| -> Vec<Panel> {
        let tr = &r.controller.trace;
        let mut py = Panel::new("time t (s)", "tip bending ΔR (cm)");
        let mut pe = Panel::new("time t (s)", "error e = r − y (cm)");
        let mut pu = Panel::new("time t (s)", "control signal u (actuation units)");
        // The baseline first, so the controller is drawn on top of it.
        if let Some(bl) = &r.baseline {
            let bt = &bl.evaluation.trace;
            py.series
                .push(Series::line("baseline y", pick(bt, w, &|q| q.y), 1));
            pe.series
                .push(Series::line("baseline", pick(bt, w, &|q| q.e), 1));
            pu.series
                .push(Series::line("baseline", pick(bt, w, &|q| q.u), 1));
        }
        py.series
            .push(Series::line("controller y", pick(tr, w, &|q| q.y), 0));
        py.series
            .push(Series::line("reference r", pick(tr, w, &|q| q.r), 5).styled(Style::Dashed));
        pe.series
            .push(Series::line("controller", pick(tr, w, &|q| q.e), 0));
        pu.series
            .push(Series::line("controller", pick(tr, w, &|q| q.u), 0));
        pe.hlines.push((0.0, 5));
        vec![py, pe, pu]
    };
    figure(
        b,
        "fig-tracking.svg",
        "Ramp tracking on the nonlinear finger: reference and output (top), tracking error (middle) and control signal (bottom), the controller against the baseline.",
        &Figure {
            title: "Finger ramp tracking".into(),
            panels: panels(win.main),
            width: 820,
            panel_height: 240,
        },
    )?;
    figure(
        b,
        "fig-checks.svg",
        "After the ramp: the hold (hunting check: residual oscillation under dry friction) and the reference step (survival check), controller against the baseline.",
        &Figure {
            title: "Hold and step on the finger".into(),
            panels: panels((win.hold.0, win.step.1)),
            width: 820,
            panel_height: 240,
        },
    )?;
    if !r.robustness.is_empty() {
        h3(b, "Robustness");
        let rows = r
            .robustness
            .iter()
            .map(|row| {
                let mut v = vec![row.name.clone()];
                match (&row.metrics, &row.error) {
                    (Some(m), _) => v.extend(metrics_rows(m)),
                    (None, e) => {
                        v.push(format!("not run: {}", e.as_deref().unwrap_or("unknown")));
                        v.extend(std::iter::repeat_n("—".to_string(), METRIC_HEAD.len() - 1));
                    }
                }
                v
            })
            .collect();
        let mut head = vec!["finger variation"];
        head.extend(METRIC_HEAD);
        table(
            b,
            "Robustness: the same controller on finger variations (one factor at a time), same scenario",
            &head,
            rows,
            None,
        );
    }
    Ok(())
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const CSS: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;max-width:900px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #1f77b4;padding-bottom:.2em}h2{margin-top:2em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left}
th{background:#f0f4f8}tr.marked td{background:#fff4c2;font-weight:600}caption{caption-side:top;font-weight:600;text-align:left;padding:.3em 0}
figure{margin:1.5em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:.92em;color:#444}
pre{background:#f6f8fa;padding:.8em;overflow-x:auto;font-size:.85em;border:1px solid #e1e4e8}";

/// The report as one self-contained HTML document.
pub fn to_html(r: &Report) -> String {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{CSS}\n</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        esc(&r.title),
        esc(&r.title)
    );
    for b in &r.blocks {
        match b {
            Block::Heading { text, sub } => {
                let t = if *sub { "h3" } else { "h2" };
                let _ = writeln!(o, "<{t}>{}</{t}>", esc(text));
            }
            Block::Para(t) => {
                let _ = writeln!(o, "<p>{}</p>", esc(t));
            }
            Block::Table {
                head,
                rows,
                marked,
                caption,
            } => {
                let _ = writeln!(
                    o,
                    "<table>\n<caption>{}</caption>\n<tr>{}</tr>",
                    esc(caption),
                    head.iter()
                        .map(|h| format!("<th>{}</th>", esc(h)))
                        .collect::<String>()
                );
                for (i, row) in rows.iter().enumerate() {
                    let cls = if Some(i) == *marked {
                        " class=\"marked\""
                    } else {
                        ""
                    };
                    let _ = writeln!(
                        o,
                        "<tr{cls}>{}</tr>",
                        row.iter()
                            .map(|c| format!("<td>{}</td>", esc(c)))
                            .collect::<String>()
                    );
                }
                o.push_str("</table>\n");
            }
            Block::Figure { file, caption, svg } => {
                let body = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
                let _ = writeln!(
                    o,
                    "<figure id=\"{}\">\n{body}\n<figcaption>{}</figcaption>\n</figure>",
                    esc(file.trim_end_matches(".svg")),
                    esc(caption)
                );
            }
            Block::Code { lang, text } => {
                let _ = writeln!(
                    o,
                    "<pre><code class=\"language-{}\">{}</code></pre>",
                    esc(lang),
                    esc(text)
                );
            }
        }
    }
    o.push_str("</body>\n</html>\n");
    o
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The report as Markdown (figures linked as the SVG files next to it).
pub fn to_markdown(r: &Report) -> String {
    let mut o = format!("# {}\n\n", r.title);
    for b in &r.blocks {
        match b {
            Block::Heading { text, sub } => {
                let _ = writeln!(o, "{} {text}\n", if *sub { "###" } else { "##" });
            }
            Block::Para(t) => {
                let _ = writeln!(o, "{t}\n");
            }
            Block::Table {
                head,
                rows,
                marked,
                caption,
            } => {
                let _ = writeln!(o, "**{caption}**\n");
                let _ = writeln!(
                    o,
                    "| {} |",
                    head.iter()
                        .map(|h| md_cell(h))
                        .collect::<Vec<_>>()
                        .join(" | ")
                );
                let _ = writeln!(o, "|{}", "---|".repeat(head.len()));
                for (i, row) in rows.iter().enumerate() {
                    let cells: Vec<String> = row
                        .iter()
                        .map(|c| {
                            if Some(i) == *marked {
                                format!("**{}**", md_cell(c))
                            } else {
                                md_cell(c)
                            }
                        })
                        .collect();
                    let _ = writeln!(o, "| {} |", cells.join(" | "));
                }
                if marked.is_some() {
                    o.push_str("\n(bold row: recommended)\n");
                }
                o.push('\n');
            }
            Block::Figure { file, caption, .. } => {
                let _ = writeln!(o, "![{}]({file})\n\n*{caption}*\n", md_cell(caption));
            }
            Block::Code { lang, text } => {
                let _ = writeln!(o, "```{lang}\n{}\n```\n", text.trim_end());
            }
        }
    }
    o
}

/// Render `s` and write `report.html`, `report.md`, the SVG figures and
/// `softpid_controller.c` into `dir` (created if missing), each file atomically
/// ([`crate::fsio::write_atomic`]).
pub fn write_report(s: &Session, dir: &Path) -> Result<Written, ReportError> {
    let r = render(s)?;
    std::fs::create_dir_all(dir).map_err(|e| ReportError::Io {
        file: dir.display().to_string(),
        source: e,
    })?;
    let put = |name: &str, text: &str| -> Result<PathBuf, ReportError> {
        let p = dir.join(name);
        crate::fsio::write_atomic(&p, text.as_bytes()).map_err(|e| ReportError::Io {
            file: p.display().to_string(),
            source: e.source,
        })?;
        Ok(p)
    };
    let mut figs = Vec::new();
    for b in &r.blocks {
        if let Block::Figure { file, svg, .. } = b {
            figs.push(put(file, svg)?);
        }
    }
    let c_source = match &r.c_source {
        Some(src) => Some(put("softpid_controller.c", src)?),
        None => None,
    };
    Ok(Written {
        html: put("report.html", &to_html(&r))?,
        markdown: put("report.md", &to_markdown(&r))?,
        figures: figs,
        c_source,
    })
}
