//! The report as data: a title, a list of [`Block`]s (headings, paragraphs, tables,
//! figures, preformatted code) and the controller's C source. The sections
//! ([`super::sections`]) append blocks; the writers ([`super::html`], [`super::markdown`])
//! turn the same list into HTML and Markdown, so both formats say the same.
//!
//! Figures are stored as finished SVG documents (rendered once by [`super::figures`]), so
//! the HTML inlines exactly the file written next to it.

use super::ReportError;
use super::figures::{self, Figure};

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
    /// A table.
    Table(Table),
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

/// A table with its caption; the `marked` row is highlighted (the recommended order).
#[derive(Debug, Clone)]
pub struct Table {
    /// Column titles.
    pub head: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
    /// Index of the highlighted row.
    pub marked: Option<usize>,
    /// Caption.
    pub caption: String,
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
    /// The model and controller as MATLAB lines (`softpid_controller.m`), when the session
    /// has a model.
    pub matlab: Option<String>,
    /// The same as python-control lines (`softpid_controller.py`).
    pub python: Option<String>,
}

/// An output format: how each kind of [`Block`] is written. [`Report::write_to`] walks the
/// blocks once, in order, for every format.
pub trait Writer {
    /// The start of the document, with its title.
    fn begin(&mut self, title: &str);
    /// A heading (level 2, or 3 with `sub`).
    fn heading(&mut self, text: &str, sub: bool);
    /// A paragraph.
    fn para(&mut self, text: &str);
    /// A table.
    fn table(&mut self, t: &Table);
    /// A figure: its file name, caption and SVG document.
    fn figure(&mut self, file: &str, caption: &str, svg: &str);
    /// Preformatted text with a language hint.
    fn code(&mut self, lang: &str, text: &str);
    /// The end of the document.
    fn end(&mut self);
}

impl Report {
    /// Write the report in the format of `w`.
    pub fn write_to(&self, w: &mut impl Writer) {
        w.begin(&self.title);
        for b in &self.blocks {
            match b {
                Block::Heading { text, sub } => w.heading(text, *sub),
                Block::Para(t) => w.para(t),
                Block::Table(t) => w.table(t),
                Block::Figure { file, caption, svg } => w.figure(file, caption, svg),
                Block::Code { lang, text } => w.code(lang, text),
            }
        }
        w.end();
    }
}

/// Append a figure: `f` rendered to SVG, saved as `file`, shown with `caption`.
pub(crate) fn figure(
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

/// Append a section heading (level 2).
pub(crate) fn h(blocks: &mut Vec<Block>, text: &str) {
    blocks.push(Block::Heading {
        text: text.into(),
        sub: false,
    });
}

/// Append a sub-heading (level 3).
pub(crate) fn h3(blocks: &mut Vec<Block>, text: &str) {
    blocks.push(Block::Heading {
        text: text.into(),
        sub: true,
    });
}

/// Append a paragraph.
pub(crate) fn p(blocks: &mut Vec<Block>, text: impl Into<String>) {
    blocks.push(Block::Para(text.into()));
}

/// Append a table; row `marked` is highlighted.
pub(crate) fn table(
    blocks: &mut Vec<Block>,
    caption: &str,
    head: &[&str],
    rows: Vec<Vec<String>>,
    marked: Option<usize>,
) {
    blocks.push(Block::Table(Table {
        head: head.iter().map(|s| s.to_string()).collect(),
        rows,
        marked,
        caption: caption.into(),
    }));
}

/// A computation error as a [`ReportError::Render`].
pub(crate) fn render_err(e: impl std::fmt::Display) -> ReportError {
    ReportError::Render(e.to_string())
}
