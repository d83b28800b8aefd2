//! The screen's chrome around the step views: the stepper sidebar (✓ done, ▶ current), the
//! status line (message, running jobs with their progress, `[modified]`), the current step's
//! field list (label and value, the selection kept in view), and the overlays drawn on top:
//! the key help, a prompt being typed (its cursor drawn as a yellow block, a selected old
//! value reversed, the line scrolled to keep the cursor in view; Open and Save as list the
//! session files, the picked one marked ▸), the quit question (y / s save and quit / n) or
//! another yes/no dialog. Also the pieces the step views share:
//! a job's progress gauge and the header and row styles of their tables.

use ratatui::buffer::Buffer;
use ratatui::layout::{Alignment, Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Gauge, Paragraph, Widget};

use super::super::keys::help_lines;
use crate::app::{App, Dialog, FieldKind, Level, Prompt, PromptTarget, RunningJob, Step};

/// The stepper: every step with ✓ when done, the current one highlighted (numbers only when
/// narrow).
pub(super) fn sidebar(app: &App, area: Rect, buf: &mut Buffer) {
    let narrow = area.width < 10;
    let lines: Vec<Line> = Step::ALL
        .iter()
        .map(|s| {
            let i = s.index();
            let mark = if app.done[i] { "✓" } else { " " };
            let cur = *s == app.step;
            let text = if narrow {
                format!("{}{}", i + 1, mark)
            } else {
                format!(
                    "{}{} {} {}",
                    if cur { "▶" } else { " " },
                    i + 1,
                    s.title(),
                    mark
                )
            };
            let style = if cur {
                Style::new()
                    .fg(Color::Black)
                    .bg(Color::Cyan)
                    .add_modifier(Modifier::BOLD)
            } else if app.done[i] {
                Style::new().fg(Color::Green)
            } else {
                Style::new()
            };
            Line::styled(text, style)
        })
        .collect();
    let title = if narrow { "" } else { "softpid" };
    Paragraph::new(lines)
        .block(Block::bordered().title(title))
        .render(area, buf);
}

/// The right part of the status line: the running jobs, `[modified]`, the help hint.
fn status_right(app: &App) -> String {
    let mut right = String::new();
    for j in &app.jobs {
        right.push_str(&format!(" {} {:>3.0}% ", j.kind.name(), 100.0 * j.progress));
    }
    if app.dirty {
        right.push_str(" [modified]");
    }
    right.push_str(" ?:help ");
    right
}

/// Rows a paragraph of `lines` takes word-wrapped into `width` columns (greedy, as ratatui's
/// `Wrap` breaks: at spaces, a word longer than the width split).
pub(super) fn wrapped_rows(lines: &[Line], width: u16) -> u16 {
    let w = width.max(1) as usize;
    let mut rows = 0u16;
    for l in lines {
        let text: String = l.spans.iter().map(|s| s.content.as_ref()).collect();
        let mut col = 0usize;
        let mut n = 1u16;
        // Empty pieces are the extra spaces of a run ("a  b"): they take a column each, except
        // at the start of a row, where the wrap trims them.
        for word in text.split(' ') {
            let len = word.chars().count();
            if len == 0 && col == 0 {
                continue;
            }
            let need = if col == 0 { len } else { col + 1 + len };
            if need <= w {
                col = need;
            } else if len <= w {
                n += 1;
                col = len;
            } else {
                // Split across rows.
                n += (if col == 0 { 0 } else { 1 }) + ((len - 1) / w) as u16;
                col = (len - 1) % w + 1;
            }
        }
        rows += n;
    }
    rows
}

/// Rows of the status line on a terminal `width` wide: as many as the message takes wrapped
/// beside the right part, at most 3 (it wraps instead of being cut).
pub(super) fn status_height(app: &App, width: u16) -> u16 {
    let room = width.saturating_sub(status_right(app).chars().count() as u16);
    wrapped_rows(&[Line::from(app.status.text.as_str())], room).clamp(1, 3)
}

/// The status line: the message left (wrapped on two rows when long), the running jobs,
/// `[modified]` and the help hint right.
pub(super) fn status(app: &App, area: Rect, buf: &mut Buffer) {
    let color = match app.status.level {
        Level::Info => Color::White,
        Level::Warn => Color::Yellow,
        Level::Error => Color::Red,
    };
    let right = status_right(app);
    let rw = (right.chars().count() as u16).min(area.width);
    let [left_a, right_a] =
        Layout::horizontal([Constraint::Fill(1), Constraint::Length(rw)]).areas(area);
    Paragraph::new(Line::styled(
        app.status.text.clone(),
        Style::new().fg(color),
    ))
    .wrap(ratatui::widgets::Wrap { trim: true })
    .render(left_a, buf);
    Paragraph::new(Line::styled(
        right,
        Style::new().fg(Color::Black).bg(Color::Gray),
    ))
    .render(right_a, buf);
}

/// `s` cut to `w` characters with a closing "…" when longer (a table cell whose whole text is
/// elsewhere on screen).
pub(super) fn ellipsis(s: &str, w: usize) -> String {
    if s.chars().count() <= w {
        return s.to_string();
    }
    let mut out: String = s.chars().take(w.saturating_sub(1)).collect();
    out.push('…');
    out
}

/// First row shown of a table of `n` rows when `visible` fit: `target` (the selected row,
/// else the recommended one) stays on screen, centred once the table scrolls.
pub(super) fn scroll_offset(target: Option<usize>, n: usize, visible: usize) -> usize {
    if visible == 0 || n <= visible {
        return 0;
    }
    target
        .unwrap_or(0)
        .saturating_sub(visible / 2)
        .min(n - visible)
}

/// The "k of n" position of a table's selection (`sel`, 0-based) for its title, with the
/// rows shown (`first`, `visible`) when it scrolls: "3 of 8 orders" or "rows 4–6 of 8 orders".
pub(super) fn position(
    sel: Option<usize>,
    n: usize,
    first: usize,
    visible: usize,
    what: &str,
) -> String {
    match sel {
        Some(i) if i < n => format!("{} of {n} {what}", i + 1),
        _ if n > visible && visible > 0 => {
            format!(
                "rows {}–{} of {n} {what}",
                first + 1,
                (first + visible).min(n)
            )
        }
        _ => format!("{n} {what}"),
    }
}

/// The current step's field list, scrolled so the selection stays visible.
pub(super) fn fields(app: &App, area: Rect, buf: &mut Buffer) {
    let n_fields = app.fields(app.step).len();
    // A selected table row (Identify) keeps the field list unscrolled.
    let sel = app.selected[app.step.index()];
    let sel_field = sel.min(n_fields.saturating_sub(1));
    let w = area.width.saturating_sub(2) as usize;
    let lines: Vec<Line> = app
        .fields(app.step)
        .iter()
        .enumerate()
        .map(|(i, fl)| {
            let text = match fl.kind {
                FieldKind::Button => fl.label.to_string(),
                _ => {
                    let lw = fl.label.chars().count();
                    let vw = fl.value.chars().count();
                    let gap = w.saturating_sub(lw + vw).max(1);
                    format!("{}{}{}", fl.label, " ".repeat(gap), fl.value)
                }
            };
            let style = if i == sel {
                Style::new().fg(Color::Black).bg(Color::Yellow)
            } else if fl.kind == FieldKind::Button {
                Style::new().fg(Color::Cyan)
            } else {
                Style::new()
            };
            Line::styled(text, style)
        })
        .collect();
    // Keep the selection visible in short areas.
    let inner_h = area.height.saturating_sub(2) as usize;
    let scroll = sel_field.saturating_sub(inner_h.saturating_sub(1));
    Paragraph::new(lines)
        .scroll((scroll as u16, 0))
        .block(Block::bordered().title(format!("{} {}", app.step.index() + 1, app.step.title())))
        .render(area, buf);
}

/// The help overlay: every key of the current step (from [`help_lines`]).
pub(super) fn help(app: &App, area: Rect, buf: &mut Buffer) {
    let lines_v = help_lines(app.step);
    let h = (lines_v.len() as u16 + 2).min(area.height);
    let w = area.width.saturating_sub(4).min(78);
    let r = centered(area, w, h);
    Clear.render(r, buf);
    let kw = lines_v
        .iter()
        .map(|l| l.0.chars().count())
        .max()
        .unwrap_or(10);
    let lines: Vec<Line> = lines_v
        .iter()
        .map(|(k, d)| {
            Line::from(vec![
                Span::raw(format!("{k:<kw$}  ")).fg(Color::Yellow),
                Span::raw(*d),
            ])
        })
        .collect();
    Paragraph::new(lines)
        .block(
            Block::bordered()
                .title(format!("keys — {} (Esc closes)", app.step.title()))
                .border_style(Style::new().fg(Color::Cyan)),
        )
        .render(r, buf);
}

/// A `w`×`h` rectangle centred in `area` (clipped to it).
fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    )
}

/// The style of a prompt's selected old value.
pub(super) fn selection_style() -> Style {
    Style::new().fg(Color::Black).bg(Color::Cyan)
}

/// The style of the character under a prompt's cursor.
pub(super) fn cursor_style() -> Style {
    Style::new().fg(Color::Black).bg(Color::Yellow)
}

/// A prompt's line in `width` columns: the text scrolled so the cursor shows, the selection
/// reversed, the character under the cursor (a space at the end) in the cursor's style.
fn prompt_line(p: &Prompt, width: usize) -> Line<'static> {
    let chars: Vec<char> = p.buffer.chars().collect();
    let cursor = p.cursor();
    let width = width.max(1);
    // The cursor is one more column at the end.
    let first = (cursor + 1).saturating_sub(width);
    let shown = |r: std::ops::Range<usize>| -> String {
        chars[r.start.min(chars.len())..r.end.min(chars.len())]
            .iter()
            .collect()
    };
    let end = (first + width).min(chars.len());
    if p.selected {
        return Line::from(vec![
            Span::styled(shown(first..end), selection_style()),
            Span::styled(" ", cursor_style()),
        ]);
    }
    let under = chars.get(cursor).map_or(" ".to_string(), |c| c.to_string());
    Line::from(vec![
        Span::raw(shown(first..cursor)),
        Span::styled(under, cursor_style()),
        Span::raw(shown(cursor + 1..end.max(cursor + 1))),
    ])
}

/// The open prompt, if any: what is being typed and, for Open/Save as, the session files.
pub(super) fn prompt(app: &App, area: Rect, buf: &mut Buffer) {
    let Some(p) = &app.prompt else {
        return;
    };
    let listing = matches!(p.target, PromptTarget::Open | PromptTarget::SaveAs);
    let w = area.width.saturating_sub(8).min(70);
    let mut lines = vec![prompt_line(p, w.saturating_sub(2) as usize)];
    if listing {
        lines.push(Line::styled(
            format!("in {}:", app.sessions_dir.display()),
            Style::new().fg(Color::Gray),
        ));
        if app.session_files.is_empty() {
            lines.push(Line::styled(
                "  (no sessions yet)",
                Style::new().fg(Color::Gray),
            ));
        }
        let picked = app.picked_session_file();
        for (i, f) in app.session_files.iter().enumerate() {
            if picked == Some(i) {
                lines.push(Line::styled(
                    format!("▸ {}", f.display()),
                    Style::new().fg(Color::Black).bg(Color::Yellow),
                ));
            } else {
                lines.push(Line::from(format!("  {}", f.display())));
            }
        }
    }
    let hint = if listing && !app.session_files.is_empty() {
        "↑↓ Tab pick · Enter confirm · Esc cancel"
    } else if p.selected {
        "type to replace · ← → edit · Enter confirm · Esc cancel"
    } else {
        "Enter confirm · Esc cancel"
    };
    let h = (lines.len() as u16 + 2).min(area.height);
    let r = centered(area, w, h);
    Clear.render(r, buf);
    Paragraph::new(lines)
        .block(
            Block::bordered()
                .title(p.title.clone())
                .title_bottom(hint)
                .border_style(Style::new().fg(Color::Yellow)),
        )
        .render(r, buf);
}

/// The open yes/no dialog, if any (quit with unsaved changes, recover a session, start a
/// long or implausible job: its warning word-wrapped, then "run anyway? (y/n)").
pub(super) fn dialog(app: &App, area: Rect, buf: &mut Buffer) {
    let Some(d) = &app.dialog else {
        return;
    };
    let mut align = Alignment::Center;
    let lines: Vec<String> = match d {
        Dialog::ConfirmQuit => vec![
            "Unsaved changes. Quit anyway?".to_string(),
            "y quit · s save and quit · n stay".to_string(),
        ],
        Dialog::Recover(p) => vec![format!("Recover the session from {}? (y/n)", p.display())],
        Dialog::LongJob { kind, warning } => {
            align = Alignment::Left;
            let width = usize::from(area.width.min(80)).saturating_sub(4).max(10);
            let mut v = word_wrap(&format!("Before the {}: {warning}.", kind.name()), width);
            v.push(format!(
                "Run the {} anyway? (y/n, Esc cancels)",
                kind.name()
            ));
            v
        }
    };
    let w = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0) as u16 + 4;
    let h = (lines.len() as u16 + 2).min(area.height);
    let r = centered(area, w.min(area.width), h);
    Clear.render(r, buf);
    Paragraph::new(lines.into_iter().map(Line::from).collect::<Vec<_>>())
        .alignment(align)
        .block(Block::bordered().border_style(Style::new().fg(Color::Yellow)))
        .render(r, buf);
}

/// `text` in lines of at most `width` characters, broken at spaces (a longer word is cut).
fn word_wrap(text: &str, width: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let mut word: Vec<char> = word.chars().collect();
        while word.len() > width {
            if !line.is_empty() {
                out.push(std::mem::take(&mut line));
            }
            out.push(word.drain(..width).collect());
        }
        let word: String = word.into_iter().collect();
        let n = line.chars().count();
        if n > 0 && n + 1 + word.chars().count() > width {
            out.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(&word);
    }
    if !line.is_empty() {
        out.push(line);
    }
    out
}

/// The progress bar of the running job `j` in a box titled `title`.
pub(super) fn job_gauge<'a>(title: &'a str, j: &RunningJob) -> Gauge<'a> {
    Gauge::default()
        .block(Block::bordered().title(title))
        .gauge_style(Style::new().fg(Color::Cyan))
        .ratio(j.progress.clamp(0.0, 1.0))
        .label(format!("{:.0}% {}", 100.0 * j.progress, j.label))
}

/// The style of a table's header row (Identify's order table, Verify's candidates).
pub(super) fn header_style() -> Style {
    Style::new().fg(Color::Cyan).add_modifier(Modifier::BOLD)
}

/// The style of a table row: the selected one highlighted, else the recommended one (★) bold
/// green.
pub(super) fn row_style(recommended: bool, selected: bool) -> Style {
    if selected {
        Style::new().fg(Color::Black).bg(Color::Yellow)
    } else if recommended {
        Style::new().fg(Color::Green).add_modifier(Modifier::BOLD)
    } else {
        Style::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn word_wrap_breaks_at_spaces_within_the_width_and_cuts_only_longer_words() {
        assert_eq!(
            word_wrap("the fastest mode is beyond the step", 12),
            ["the fastest", "mode is", "beyond the", "step"]
        );
        assert_eq!(word_wrap("abcdefghij x", 4), ["abcd", "efgh", "ij x"]);
        assert!(word_wrap("", 5).is_empty());
    }

    #[test]
    fn wrapped_rows_counts_word_wrap_with_space_runs_and_long_words() {
        let rows = |s: &str, w| wrapped_rows(&[Line::from(s)], w);
        assert_eq!(rows("closed loop stable   loop type 2", 32), 1);
        // The three spaces count: 33 columns do not fit in 31.
        assert_eq!(rows("closed loop stable   loop type 2", 31), 2);
        assert_eq!(rows("abcdefghij", 4), 3);
        assert_eq!(rows("", 10), 1);
    }

    #[test]
    fn scroll_offset_keeps_the_target_on_screen_and_centred() {
        assert_eq!(scroll_offset(Some(7), 8, 3), 5);
        assert_eq!(scroll_offset(Some(4), 8, 3), 3);
        assert_eq!(scroll_offset(Some(0), 8, 3), 0);
        assert_eq!(scroll_offset(Some(5), 4, 10), 0);
        assert_eq!(position(Some(7), 8, 5, 3, "orders"), "8 of 8 orders");
        assert_eq!(position(None, 8, 5, 3, "orders"), "rows 6–8 of 8 orders");
    }
}
