//! Step 3, Identify: the order table (one row per model order n: structure, AIC/BIC, FPE,
//! RMSE in 10⁻³ cm, fit and validation fit in %, stability, cancellations, whiteness, and how
//! many trials pick it) with the recommended row (★) and the selection, and beside it the
//! identification job's progress and the recommendation's reason. Fit criteria are
//! docs/architecture.md §3.6.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Cell, Paragraph, Row, Table, Widget, Wrap};

use super::Areas;
use super::chrome::{header_style, position, row_style, scroll_offset, wrapped_rows};
use crate::app::text;
use crate::app::{App, JobKind, Step};

/// Columns of the order table that fit `width` (inside the border): (index into
/// [`text::ORDER_COLUMNS`], width), each as wide as its header or widest cell. Columns are
/// dropped from the least telling (cancellations, whiteness, FPE, the estimation fit — the
/// Validate step and the report show them) until the rest fit, so every column shown is whole.
fn order_columns(width: u16, t: &crate::ident::order_table::OrderTable) -> Vec<(usize, u16)> {
    let cells: Vec<[String; 11]> = t.rows.iter().map(text::order_cells).collect();
    let w = |c: usize| -> u16 {
        cells
            .iter()
            .map(|r| r[c].chars().count())
            .chain(std::iter::once(text::ORDER_COLUMNS[c].chars().count()))
            .max()
            .unwrap_or(1) as u16
    };
    // Most telling first: structure, AIC, BIC, RMSE, fresh fit, picks, stable, fit, FPE, …
    let priority = [0, 1, 2, 4, 6, 10, 7, 5, 3, 9, 8];
    let mut keep: Vec<usize> = priority.to_vec();
    // The order cell (4) and a space after each column.
    let total = |k: &[usize]| 4 + k.iter().map(|&c| w(c) + 1).sum::<u16>();
    while keep.len() > 1 && total(&keep) > width {
        keep.pop();
    }
    keep.sort_unstable();
    keep.into_iter().map(|c| (c, w(c))).collect()
}

/// The summary lines: progress, the recommendation and its reason, the table's settings
/// (and the chosen order where there is room: `narrow` leaves it to the table's ✔).
fn summary(app: &App, narrow: bool) -> Vec<Line<'static>> {
    let mut info: Vec<Line> = Vec::new();
    if let Some(j) = app.job(JobKind::Identify) {
        info.push(Line::styled(
            format!("running {:.0}% — {}", 100.0 * j.progress, j.label),
            Style::new().fg(Color::Cyan),
        ));
    }
    match (
        &app.session.experiment.dataset,
        &app.session.identification.order_table,
    ) {
        (None, _) => info.push(Line::from("no dataset yet: run the experiment (step 2)")),
        (Some(_), None) => info.push(Line::from(
            "Enter on [Run identification] fits the order table",
        )),
        (Some(_), Some(t)) => {
            if let Some(r) = &t.recommended {
                let head = Span::styled(
                    format!("recommended n = {} ★", r.n),
                    Style::new().fg(Color::Green).bold(),
                );
                if narrow {
                    // One paragraph: the reason starts with "n = …:".
                    info.push(Line::from(vec![
                        head,
                        Span::raw(format!(" — {}", r.reason)),
                    ]));
                } else {
                    info.push(Line::from(head));
                    info.push(Line::from(r.reason.clone()));
                }
            }
            info.push(Line::from(text::table_settings(t)));
            if let Some(n) = app.chosen_order
                && !narrow
            {
                info.push(Line::from(format!(
                    "chosen model: n = {n} ✔ (Enter on a row to change)"
                )));
            }
        }
    }
    info
}

/// Where the summary and the order table go inside `area` (the summary in `aside` when it
/// is not empty, else above the table: whole, the table keeping its header and three rows).
/// On narrow screens the summary drops its last lines (the table's settings; the report and
/// `softpid identify` print them) rather than cut the reason.
fn areas(area: Rect, aside: Rect, info: &mut Vec<Line>) -> (Rect, Rect) {
    if aside.width > 0 {
        return (aside, area);
    }
    let cap = area.height.saturating_sub(6);
    let rows = |info: &[Line]| wrapped_rows(info, area.width.saturating_sub(2)) + 2;
    while info.len() > 1 && rows(info) > cap {
        info.pop();
    }
    let h = rows(info).min(cap).max(3.min(area.height));
    let [a, b] = Layout::vertical([Constraint::Length(h), Constraint::Fill(1)]).areas(area);
    (a, b)
}

/// The order-table row selected (0-based; None: a field is selected, or no table).
fn selected_row(app: &App, n: usize) -> Option<usize> {
    app.selected[Step::Identify.index()]
        .checked_sub(app.identify_rows_start())
        .filter(|i| *i < n)
}

/// First order-table row shown when `visible` fit: the selected row, else the recommended.
fn first_row(app: &App, t: &crate::ident::order_table::OrderTable, visible: usize) -> usize {
    let rec = t.recommended.as_ref().map(|r| r.n);
    let rec_row = t.rows.iter().position(|r| Some(r.n) == rec);
    scroll_offset(
        selected_row(app, t.rows.len()).or(rec_row),
        t.rows.len(),
        visible,
    )
}

/// The rows of the order table on screen (inside its border, below the header) and the index
/// of the first order shown; None without a table or room.
pub fn identify_table_rows(l: &Areas, app: &App) -> Option<(Rect, usize)> {
    let t = app.session.identification.order_table.as_ref()?;
    let mut info = summary(app, l.aside.width == 0);
    let (_, table) = areas(l.content, l.aside, &mut info);
    if table.height < 4 || table.width < 3 {
        return None;
    }
    let rows = Rect::new(table.x + 1, table.y + 2, table.width - 2, table.height - 3);
    Some((rows, first_row(app, t, rows.height as usize)))
}

/// Draw the Identify step: the order table into `area`, its summary into `aside` (or above
/// the table when `aside` is empty).
pub(super) fn render(app: &App, area: Rect, aside: Rect, buf: &mut Buffer) {
    let narrow = aside.width == 0;
    let mut info = summary(app, narrow);
    let (info_area, table_area) = areas(area, aside, &mut info);
    Paragraph::new(info)
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title("order selection"))
        .render(info_area, buf);
    let Some(t) = &app.session.identification.order_table else {
        return;
    };
    let n = t.rows.len();
    let sel = selected_row(app, n);
    let rec = t.recommended.as_ref().map(|r| r.n);
    let visible = table_area.height.saturating_sub(3) as usize;
    let first = first_row(app, t, visible);
    let cols = order_columns(table_area.width.saturating_sub(2), t);
    let rows: Vec<Row> = t
        .rows
        .iter()
        .enumerate()
        .skip(first)
        .take(visible)
        .map(|(i, r)| {
            let mut mark = String::from(if Some(r.n) == rec { "★" } else { " " });
            mark.push(if app.chosen_order == Some(r.n) {
                '✔'
            } else {
                ' '
            });
            let cells = text::order_cells(r);
            let cells = std::iter::once(Cell::from(format!("{mark}{}", r.n)))
                .chain(cols.iter().map(|c| Cell::from(cells[c.0].clone())));
            Row::new(cells).style(row_style(Some(r.n) == rec, sel == Some(i)))
        })
        .collect();
    let header =
        Row::new(std::iter::once("n").chain(cols.iter().map(|c| text::ORDER_COLUMNS[c.0])))
            .style(header_style());
    let widths: Vec<Constraint> = std::iter::once(Constraint::Length(4))
        .chain(cols.iter().map(|c| {
            if c.0 == 10 {
                Constraint::Fill(1)
            } else {
                Constraint::Length(c.1)
            }
        }))
        .collect();
    let pos = position(sel, n, first, visible, "orders");
    let title = if narrow {
        format!("order table, {pos} (★ recommended, ✔ chosen)")
    } else {
        format!(
            "order table, {pos} ({:?}; ★ recommended, ✔ chosen; picks: trials choosing it by AIC/BIC/FPE/val fit)",
            t.structure
        )
    };
    Table::new(rows, widths)
        .header(header)
        .column_spacing(1)
        .block(Block::bordered().title(title))
        .render(table_area, buf);
}
