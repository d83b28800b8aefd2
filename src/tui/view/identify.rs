//! Step 3, Identify: the order table (one row per model order n: structure, AIC/BIC, FPE,
//! RMSE in 10⁻³ cm, fit and validation fit in %, stability, cancellations, whiteness, and how
//! many trials pick it) with the recommended row (★) and the selection, and beside it the
//! identification job's progress and the recommendation's reason. Fit criteria are
//! docs/architecture.md §3.6.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::text::Line;
use ratatui::widgets::{Block, Cell, Paragraph, Row, Table, Widget, Wrap};

use super::chrome::{header_style, row_style};
use crate::app::text;
use crate::app::{App, JobKind, Step};

/// Draw the Identify step: the order table into `area`, its summary into `aside` (or above
/// the table when `aside` is empty).
pub(super) fn render(app: &App, area: Rect, aside: Rect, buf: &mut Buffer) {
    // Beside the fields (wide terminals): progress, the recommendation and its reason.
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
                info.push(
                    Line::from(format!("recommended n = {} ★", r.n))
                        .fg(Color::Green)
                        .bold(),
                );
                info.push(Line::from(r.reason.clone()));
            }
            info.push(Line::from(text::table_settings(t)));
            if let Some(n) = app.chosen_order {
                info.push(Line::from(format!(
                    "chosen model: n = {n} (Enter on a row to change)"
                )));
            }
        }
    }
    let (info_area, table_area) = if aside.width > 0 {
        (aside, area)
    } else {
        let h = (info.len() as u16 + 2).min(area.height / 2);
        let [a, b] = Layout::vertical([Constraint::Length(h), Constraint::Fill(1)]).areas(area);
        (a, b)
    };
    Paragraph::new(info)
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title("order selection"))
        .render(info_area, buf);
    let Some(t) = &app.session.identification.order_table else {
        return;
    };
    let sel = app.selected[Step::Identify.index()];
    let start = app.identify_rows_start();
    let rec = t.recommended.as_ref().map(|r| r.n);
    let rows: Vec<Row> = t
        .rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mark = if Some(r.n) == rec { "★" } else { " " };
            let cells = std::iter::once(Cell::from(format!("{mark}{}", r.n)))
                .chain(text::order_cells(r).map(Cell::from));
            Row::new(cells).style(row_style(Some(r.n) == rec, start + i == sel))
        })
        .collect();
    let header = Row::new(std::iter::once("n").chain(text::ORDER_COLUMNS)).style(header_style());
    let widths = [
        Constraint::Length(3),
        Constraint::Length(11),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(8),
        Constraint::Length(6),
        Constraint::Length(6),
        Constraint::Length(6),
        Constraint::Length(4),
        Constraint::Length(5),
        Constraint::Fill(1),
    ];
    Table::new(rows, widths)
        .header(header)
        .column_spacing(1)
        .block(Block::bordered().title(format!(
            "order table ({:?}; ★ recommended; picks: trials choosing it by AIC/BIC/FPE/val fit)",
            t.structure
        )))
        .render(table_area, buf);
}
