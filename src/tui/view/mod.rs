//! The terminal screen, drawn from a read-only `&App`: [`render`] lays it out ([`layout`]) and
//! hands each part to a free function of its own file — the stepper, status line, field list
//! and overlays in `chrome`, one file per workflow step (`finger`, `experiment`, `identify`,
//! `validate`, `tune`, `verify`, `simulate`, `report`, as `src/gui` has one per step), the
//! chart helpers in `chart`. View-only state (the help overlay, the z-plane's ζ/ωn grid) is in [`ViewState`].
//!
//! Layout: a stepper sidebar (✓ done, ▶ current), the current step's field list and its
//! plots, and a status line with messages and job progress. Plots are ratatui `Chart`s
//! (signals in their units, docs/architecture.md §3.1: t in s, u in actuation units, ΔR in
//! cm) and `Canvas`es (the finger chain in cm, the z-plane root locus). Below
//! [`MIN_WIDTH`]×[`MIN_HEIGHT`] only a "terminal too small" message is drawn.

mod chart;
mod chrome;
mod experiment;
mod finger;
mod identify;
mod report;
mod simulate;
mod state;
mod tune;
mod validate;
mod verify;

use ratatui::buffer::Buffer;
use ratatui::layout::{Alignment, Constraint, Layout, Rect};
use ratatui::style::Stylize;
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use crate::app::{App, Step};

pub use identify::identify_table_rows;
pub use state::ViewState;
pub use verify::verify_table_rows;

/// Smallest usable terminal width.
pub const MIN_WIDTH: u16 = 40;
/// Smallest usable terminal height.
pub const MIN_HEIGHT: u16 = 12;

/// Where the parts of the screen go.
#[derive(Debug, Clone, Copy)]
pub struct Areas {
    /// Stepper.
    pub sidebar: Rect,
    /// Field list of the current step (with its border).
    pub fields: Rect,
    /// Plots and results.
    pub content: Rect,
    /// Beside the field list, for steps whose plots go below it (Identify, Validate).
    pub aside: Rect,
    /// Status line.
    pub status: Rect,
}

/// Width of the field list on wide terminals.
const FIELDS_WIDTH: u16 = 34;
/// Width of the Verify step's field list ("[ Run verification on the finger ]" in full).
const VERIFY_FIELDS_WIDTH: u16 = 38;

/// The layout of a terminal of size `area` for the app's current step; None when it is too
/// small.
pub fn layout(area: Rect, app: &App) -> Option<Areas> {
    if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
        return None;
    }
    // The status line takes a second row when its message would be cut on one.
    let status_h = chrome::status_height(app, area.width);
    let [body, status] =
        Layout::vertical([Constraint::Fill(1), Constraint::Length(status_h)]).areas(area);
    // "▶2 Experiment ✓" is 15 characters: 17 with the border, so every ✓ shows.
    let side_w = if area.width >= 70 { 17 } else { 6 };
    let [sidebar, main] =
        Layout::horizontal([Constraint::Length(side_w), Constraint::Fill(1)]).areas(body);
    let areas = |fields, content, aside| {
        Some(Areas {
            sidebar,
            fields,
            content,
            aside,
            status,
        })
    };
    let n_fields = app.fields(app.step).len() as u16;
    let top = matches!(app.step, Step::Identify | Step::Validate | Step::Verify);
    // The Verify buttons are long; its table gets the full width below them.
    let fields_w = if app.step == Step::Verify {
        VERIFY_FIELDS_WIDTH
    } else {
        FIELDS_WIDTH
    };
    if app.step == Step::Simulate && main.width >= 66 {
        let [col, c] =
            Layout::horizontal([Constraint::Length(FIELDS_WIDTH), Constraint::Fill(1)]).areas(main);
        let [f, a] =
            Layout::vertical([Constraint::Length(n_fields + 2), Constraint::Fill(1)]).areas(col);
        return areas(f, c, a);
    }
    if n_fields == 0 {
        return areas(Rect::default(), main, Rect::default());
    }
    // Narrow terminals stack the field list above the plots: as tall as its fields, at most
    // 40 % of the height (the list scrolls to its selection), so the plots and tables keep
    // the room their labels need.
    let stacked = || {
        let h = (n_fields + 2).min(main.height * 2 / 5).max(3);
        Layout::vertical([Constraint::Length(h), Constraint::Fill(1)]).areas::<2>(main)
    };
    if top && main.width >= 66 {
        let h = (n_fields + 2).max(5).min(main.height / 2);
        let [t, c] = Layout::vertical([Constraint::Length(h), Constraint::Fill(1)]).areas(main);
        let [f, a] =
            Layout::horizontal([Constraint::Length(fields_w), Constraint::Fill(1)]).areas(t);
        return areas(f, c, a);
    }
    let (fields, content) = if app.step == Step::Verify {
        // Two buttons: the candidate table gets the rest.
        let [f, c] =
            Layout::vertical([Constraint::Length(n_fields + 2), Constraint::Fill(1)]).areas(main);
        (f, c)
    } else if main.width >= 66 {
        let [f, c] =
            Layout::horizontal([Constraint::Length(FIELDS_WIDTH), Constraint::Fill(1)]).areas(main);
        (f, c)
    } else {
        let [f, c] = stacked();
        (f, c)
    };
    areas(fields, content, Rect::default())
}

/// The box drawn instead of a step whose inputs are missing: what is missing (`what`).
fn not_available(area: Rect, buf: &mut Buffer, step: Step, what: &str) {
    let text = vec![
        Line::from(""),
        Line::from(format!("{} — not available yet", step.title())).bold(),
        Line::from(""),
        Line::from(what.to_string()),
    ];
    Paragraph::new(text)
        .alignment(Alignment::Center)
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title(step.title()))
        .render(area, buf);
}

/// Draw the whole screen of `app` into `buf` over `area`, with the drawing-only state `view`.
pub fn render(app: &App, view: &ViewState, area: Rect, buf: &mut Buffer) {
    let Some(l) = layout(area, app) else {
        Paragraph::new(vec![
            Line::from("terminal too small"),
            Line::from(format!("need at least {MIN_WIDTH}×{MIN_HEIGHT}")),
        ])
        .alignment(Alignment::Center)
        .wrap(Wrap { trim: true })
        .render(area, buf);
        return;
    };
    chrome::sidebar(app, l.sidebar, buf);
    chrome::status(app, l.status, buf);
    let content = l.content;
    if !app.fields(app.step).is_empty() {
        chrome::fields(app, l.fields, buf);
    }
    match app.step {
        Step::Finger => finger::render(app, content, buf),
        Step::Experiment => experiment::render(app, content, buf),
        Step::Identify => identify::render(app, content, l.aside, buf),
        Step::Validate => validate::render(app, content, l.aside, buf),
        Step::Tune => tune::render(app, view, content, buf),
        Step::Verify => verify::render(app, content, l.aside, buf),
        Step::Simulate => simulate::render(app, content, l.aside, buf),
        Step::Report => report::render(app, content, buf),
    }
    if view.help {
        chrome::help(app, area, buf);
    }
    chrome::prompt(app, area, buf);
    chrome::dialog(app, area, buf);
}

/// The screen as a widget, for `Frame::render_widget(&app, area)` (the tests and benches):
/// [`render`] with the shared [`ViewState::shared`].
impl Widget for &App {
    fn render(self, area: Rect, buf: &mut Buffer) {
        render(self, ViewState::shared(), area, buf);
    }
}
