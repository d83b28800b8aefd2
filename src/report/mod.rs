//! Reports: a session rendered as `report.html` (self-contained: inline SVG and CSS, no
//! network, no scripts), `report.md` with the same content, one SVG file per figure, the
//! controller as ready-to-paste C (`softpid_controller.c`, [`ccode`]) and the model and
//! controller as MATLAB and python-control lines (`softpid_controller.m`,
//! `softpid_controller.py`, [`exports`]), which the report also shows.
//!
//! The report is built once as a list of [`Block`]s (headings, paragraphs, tables, figures,
//! code; [`document`]) by one file per section (`sections/`: overview, finger, experiment,
//! identification, controller selection, controller, closed loop on the finger), each
//! rendering what the session holds, and written in both formats from that list
//! ([`html`], [`markdown`]: one [`document::Writer`] each), so HTML and Markdown say the
//! same. Every figure has axis titles with units and a caption. Steps that have not run yet
//! in the session get a sentence saying so instead of their section's figures.
//!
//! Units: t in s, u in actuation units, y = ΔR in cm, ω in rad/s, f in Hz, magnitudes in dB,
//! phases in degrees.
//!
//! ```no_run
//! let s = softpid::session::Session::default_scenario();
//! softpid::report::write_report(&s, std::path::Path::new("out")).unwrap();
//! ```

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::session::Session;

pub mod ccode;
pub mod document;
pub mod exports;
pub mod figures;
pub mod html;
pub mod markdown;
mod sections;
mod text;

pub use document::{Block, Report, Table};
pub use html::to_html;
pub use markdown::to_markdown;
pub use sections::verdict::sentence as verdict;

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
    /// `DIR/softpid_controller.m` and `DIR/softpid_controller.py`, when there is a model.
    pub exports: Vec<PathBuf>,
}

/// Build the report of a session (validated first).
pub fn render(s: &Session) -> Result<Report, ReportError> {
    s.validate()?;
    let mut b: Vec<Block> = Vec::new();
    let title = format!("softpid report — {}", s.name);
    sections::overview::section(s, &mut b);
    sections::finger::section(s, &mut b);
    sections::experiment::section(s, &mut b)?;
    sections::identification::section(s, &mut b)?;
    sections::selection::section(s, &mut b);
    let c_source = sections::controller::section(s, &mut b)?;
    let matlab = exports::matlab_script(s);
    let python = exports::python_script(s);
    sections::controller::exports_section(matlab.as_deref(), python.as_deref(), &mut b);
    sections::simulation::section(s, &mut b)?;
    Ok(Report {
        title,
        blocks: b,
        c_source,
        matlab,
        python,
    })
}

/// Render `s` and write `report.html`, `report.md`, the SVG figures,
/// `softpid_controller.c`, `softpid_controller.m` and `softpid_controller.py` into `dir`
/// (created if missing), each file atomically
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
    let mut exports = Vec::new();
    if let Some(m) = &r.matlab {
        exports.push(put("softpid_controller.m", m)?);
    }
    if let Some(py) = &r.python {
        exports.push(put("softpid_controller.py", py)?);
    }
    Ok(Written {
        html: put("report.html", &to_html(&r))?,
        markdown: put("report.md", &to_markdown(&r))?,
        figures: figs,
        c_source,
        exports,
    })
}
