//! Step 8, Report: the session (name, file, autosave), what it holds (finger, dataset, model,
//! controller), the exports written so far, and the sessions in the sessions folder.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style, Stylize};
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use crate::app::App;

/// Draw the Report step into `area`: the session, its exports and the saved sessions.
pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let s = &app.session;
    let sum = app.session_summary();
    let mut lines = vec![
        Line::from(format!("session  {}", s.name)).bold(),
        Line::from(format!("file     {}", sum.saved)),
        Line::from(format!("autosave {}", app.autosave.path().display())),
        Line::from(""),
        Line::from(format!("finger     {}", s.finger.definition.name)),
        Line::from(format!("dataset    {}", sum.dataset)),
        Line::from(format!("model      {}", sum.model)),
        Line::from(format!("controller {}", sum.controller)),
        Line::from(""),
    ];
    if app.exports.is_empty() {
        lines.push(Line::styled(
            "nothing exported yet",
            Style::new().fg(Color::Gray),
        ));
    } else {
        lines.push(Line::from("exported:"));
        for e in &app.exports {
            lines.push(Line::from(format!("  {e}")));
        }
    }
    lines.push(Line::from(""));
    lines.push(Line::from(format!(
        "sessions in {}:",
        app.sessions_dir.display()
    )));
    if app.session_files.is_empty() {
        lines.push(Line::styled("  (none)", Style::new().fg(Color::Gray)));
    }
    for f in &app.session_files {
        lines.push(Line::from(format!("  {}", f.display())));
    }
    Paragraph::new(lines)
        .wrap(Wrap { trim: false })
        .block(Block::bordered().title("session and exports"))
        .render(area, buf);
}
