//! Step 6, Verify: the plant verification — every candidate controller and the Tune one run on
//! the nonlinear finger (ramp RMSE* after the first flip in cm, hold peak-to-peak in cm,
//! hunting frequency in Hz, the step, the verdict), the recommended row (★) and the adopted one
//! (✔), the selected candidate's gains and verdict, and the job's progress. The job is
//! docs/architecture.md §8; the scenario §3.10.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::Line;
use ratatui::widgets::{Block, Cell, Paragraph, Row, Table, Widget, Wrap};

use super::chrome::{
    ellipsis, header_style, job_gauge, position, row_style, scroll_offset, wrapped_rows,
};
use super::{Areas, not_available};
use crate::app::text::fmt_opt as f;
use crate::app::{App, JobKind, Step};

/// Height of the Verify step's box of the selected candidate (its gains, verdict and the
/// session controller's line).
const VERIFY_DETAILS_HEIGHT: u16 = 6;

/// Where the Verify step's parts go inside its content area (`aside` empty on narrow
/// terminals: the summary then goes above the table).
#[derive(Debug, Clone, Copy)]
struct VerifyAreas {
    /// Progress gauge while the job runs (empty otherwise).
    gauge: Rect,
    /// The summary, when it is not beside the fields.
    info: Rect,
    /// The candidate table with its border.
    table: Rect,
    /// The selected candidate's gains and verdict, and the session controller.
    details: Rect,
}

/// The summary: what the step does, or the recommendation and how many qualify.
fn summary(app: &App) -> Vec<Line<'static>> {
    let ver = app.session.verification.result.as_ref();
    let mut info: Vec<Line> = Vec::new();
    match ver {
        None => info.push(Line::from(
            "no candidate table yet: Enter on [Run verification on the finger]",
        )),
        Some(v) => {
            match v.recommended() {
                Some(c) => {
                    info.push(
                        Line::from(format!("★ {}", c.candidate.name))
                            .fg(Color::Green)
                            .bold(),
                    );
                    info.push(Line::from(format!(
                        "RMSE* {} cm after the 1st flip",
                        f(Some(c.metrics.after_first_flip.rmse), 4)
                    )));
                }
                None => info.push(
                    Line::from("no candidate qualifies on the finger")
                        .fg(Color::Red)
                        .bold(),
                ),
            }
            if let Some(why) = &v.reach {
                info.push(Line::from(why.clone()).fg(Color::Red));
            }
            if let Some(c) = &app.session.finger.calibration {
                info.push(Line::from(c.summary()));
            }
            if let Some(c) = &app.session.verification.on_plant {
                info.push(
                    Line::from(format!("on the external plant: {}", c.summary())).fg(
                        if c.all_pass() {
                            Color::Green
                        } else {
                            Color::Yellow
                        },
                    ),
                );
            }
            info.push(Line::from(format!(
                "{}{}",
                v.count_line(),
                if v.skipped.is_empty() {
                    String::new()
                } else {
                    format!("; {} designs not made", v.skipped.len())
                }
            )));
        }
    }
    info
}

/// The summary goes beside the fields when it fits there whole, else above the table.
fn summary_beside(aside: Rect, app: &App) -> bool {
    aside.width > 2 && wrapped_rows(&summary(app), aside.width - 2) + 2 <= aside.height
}

fn verify_areas(content: Rect, aside: Rect, app: &App) -> VerifyAreas {
    let gauge_h = if app.job(JobKind::Verify).is_some() && content.height >= 9 {
        3
    } else {
        0
    };
    // The summary above the table when it does not fit beside the fields, where there is
    // room for both: as many rows as it wraps to.
    let info_h = if !summary_beside(aside, app) && content.height >= 16 {
        (wrapped_rows(&summary(app), content.width.saturating_sub(2)) + 2).min(7)
    } else {
        0
    };
    let details_h = if content.height.saturating_sub(gauge_h + info_h) >= 12 {
        VERIFY_DETAILS_HEIGHT
    } else {
        0
    };
    let [gauge, info, table, details] = Layout::vertical([
        Constraint::Length(gauge_h),
        Constraint::Length(info_h),
        Constraint::Fill(1),
        Constraint::Length(details_h),
    ])
    .areas(content);
    VerifyAreas {
        gauge,
        info,
        table,
        details,
    }
}

/// First candidate shown when `visible` rows fit: the selected row (or, with a field
/// selected, the recommended one) stays on screen, centred once the table scrolls.
fn verify_offset(app: &App, n: usize, visible: usize) -> usize {
    let target = app.selected_candidate().or_else(|| {
        app.session
            .verification
            .result
            .as_ref()
            .and_then(|v| v.recommended)
    });
    scroll_offset(target, n, visible)
}

/// The rows of the Verify step's candidate table on screen (inside its border, below the
/// header) and the index of the first candidate shown; None without a table or room.
pub fn verify_table_rows(l: &Areas, app: &App) -> Option<(Rect, usize)> {
    let v = app.session.verification.result.as_ref()?;
    let t = verify_areas(l.content, l.aside, app).table;
    if t.height < 4 || t.width < 3 {
        return None;
    }
    let rows = Rect::new(t.x + 1, t.y + 2, t.width - 2, t.height - 3);
    Some((
        rows,
        verify_offset(app, v.candidates.len(), rows.height as usize),
    ))
}

/// Draw the Verify step: the gauge, table and details into `area`, the summary into `aside`
/// (or above the table when `aside` is empty).
pub(super) fn render(app: &App, area: Rect, aside: Rect, buf: &mut Buffer) {
    let s = &app.session;
    if s.identification.model.is_none() || s.experiment.dataset.is_none() {
        not_available(
            area,
            buf,
            Step::Verify,
            "No model yet: run the experiment (step 2), identify a model (step 3) and tune (step 5); then every candidate runs on the finger here.",
        );
        return;
    }
    let a = verify_areas(area, aside, app);
    let ver = s.verification.result.as_ref();
    let info = summary(app);
    let info_area = if summary_beside(aside, app) {
        aside
    } else {
        a.info
    };
    Paragraph::new(info)
        .wrap(Wrap { trim: true })
        .block(
            Block::bordered().title(if ver.is_some_and(|v| v.recommended.is_some()) {
                "plant verification: recommended"
            } else {
                "plant verification"
            }),
        )
        .render(info_area, buf);
    if let Some(j) = app.job(JobKind::Verify)
        && a.gauge.height > 0
    {
        job_gauge("running every candidate on the finger (Esc cancels)", j).render(a.gauge, buf);
    }
    let Some(v) = ver else {
        if app.job(JobKind::Verify).is_none() {
            let text = vec![
                Line::from(""),
                Line::from("The plant verification").bold(),
                Line::from(""),
                Line::from(
                    "Every candidate design (Ziegler–Nichols and Tyreus–Luyben PID + extra integrator on the model and its order-table neighbours, stiffened copies, the optimised and robust designs, robust PI/PID (Ms ≤ 1.6, 1.4, 1.2 on the model and its neighbours) with and without the reference feed-forward, the ARX baseline) and your Tune controller run on the nonlinear finger: the thesis ramp (0.1 cm/s, flips every 5 s), a 10 s hold and a 0.25 cm step.",
                ),
                Line::from(""),
                Line::from(
                    "A candidate qualifies when it is stable on its design model and on the finger, holds still in the hold (2A ≤ 0.005 cm), survives the steps (+0.25 and −0.25 cm from the rest, +0.25 cm from the ramp's top) and recovers from a tip contact — on the nominal finger and on every plant case (friction ×0.5/×2, stiffness ×0.85/×1.15, a 10 g tip mass, noise, u₀ = 20 and 35); the recommended one (★) has the lowest worst-case ramp RMSE after the first flip. Enter on a row adopts it as the session's controller.",
                ),
                Line::from(""),
                Line::styled(app.adoption_line(), Style::new().fg(Color::Yellow)),
            ];
            Paragraph::new(text)
                .wrap(Wrap { trim: true })
                .block(Block::bordered().title("candidates"))
                .render(a.table.union(a.details), buf);
        }
        return;
    };
    let adopted = s.verification.adopted.as_ref().and_then(|x| x.candidate);
    let sel = app.selected_candidate();
    let n = v.candidates.len();
    let visible = a.table.height.saturating_sub(3) as usize;
    // Below ~70 columns: name, RMSE* and verdict only (the full row is in the box below).
    let narrow = a.table.width < 70;
    let first = verify_offset(app, n, visible);
    let name_w = v
        .candidates
        .iter()
        .map(|c| c.candidate.name.chars().count())
        .max()
        .unwrap_or(9)
        .clamp(9, 38) as u16;
    let model_w = v
        .candidates
        .iter()
        .map(|c| c.candidate.model.chars().count())
        .max()
        .unwrap_or(5)
        .clamp(5, 12) as u16;
    // The verdict column takes what the others leave (border, marks and spacing included).
    let fixed: u16 = if narrow {
        2 + 6 + 3
    } else {
        2 + name_w + model_w + 6 + 6 + 6 + 4 + 5 + 8
    };
    let verdict_w = if narrow {
        // name and verdict share the rest 2:1.
        (a.table.width.saturating_sub(2 + fixed) / 3) as usize
    } else {
        a.table.width.saturating_sub(2 + fixed) as usize
    };
    let rows: Vec<Row> = v
        .candidates
        .iter()
        .enumerate()
        .skip(first)
        .take(visible)
        .map(|(i, c)| {
            let m = &c.metrics;
            let mut mark = String::new();
            mark.push(if v.recommended == Some(i) { '★' } else { ' ' });
            mark.push(if adopted == Some(i) { '✔' } else { ' ' });
            let verdict = c.verdict();
            let verdict_style = if verdict.qualifies {
                Style::new().fg(Color::Green)
            } else {
                Style::new().fg(Color::Red)
            };
            // Cut with "…" where the column ends: the box below has the selected row whole.
            let verdict_cell =
                Cell::from(ellipsis(&verdict.text(), verdict_w)).style(verdict_style);
            let rmse = Cell::from(f(Some(m.after_first_flip.rmse), 4));
            let cells = if narrow {
                vec![
                    Cell::from(mark),
                    Cell::from(c.candidate.name.clone()),
                    rmse,
                    verdict_cell,
                ]
            } else {
                vec![
                    Cell::from(mark),
                    Cell::from(c.candidate.name.clone()),
                    Cell::from(c.candidate.model.clone()),
                    rmse,
                    Cell::from(c.worst_cell()),
                    Cell::from(f(m.hold.map(|h| h.line_ptp()), 4)),
                    Cell::from(
                        m.hold
                            .filter(|_| !m.holds_still())
                            .map_or("—".to_string(), |h| format!("{:.2}", h.freq_y_hz)),
                    ),
                    Cell::from(if m.step_ok() { "ok" } else { "fails" }),
                    verdict_cell,
                ]
            };
            Row::new(cells).style(row_style(v.recommended == Some(i), sel == Some(i)))
        })
        .collect();
    let header = Row::new(if narrow {
        vec!["", "candidate", "RMSE*", "verdict"]
    } else {
        vec![
            "",
            "candidate",
            "model",
            "RMSE*",
            "worst",
            "2A",
            "hunt",
            "step",
            "verdict",
        ]
    })
    .style(header_style());
    let widths = if narrow {
        vec![
            Constraint::Length(2),
            Constraint::Fill(2),
            Constraint::Length(6),
            Constraint::Fill(1),
        ]
    } else {
        vec![
            Constraint::Length(2),
            Constraint::Length(name_w),
            Constraint::Length(model_w),
            Constraint::Length(6),
            Constraint::Length(6),
            Constraint::Length(6),
            Constraint::Length(4),
            Constraint::Length(5),
            Constraint::Fill(1),
        ]
    };
    let pos = position(sel, n, first, visible, "candidates");
    Table::new(rows, widths)
        .header(header)
        .column_spacing(1)
        .block(Block::bordered().title(format!(
            "{pos} (★ recommended, ✔ adopted; RMSE*: ramp after 1st flip, cm)"
        )))
        .render(a.table, buf);
    if a.details.height < 3 {
        return;
    }
    // The selected (else the recommended) row in full, and the session's controller.
    let shown = sel.or(v.recommended).and_then(|i| v.candidates.get(i));
    let mut lines: Vec<Line> = Vec::new();
    let title = match shown {
        Some(c) => {
            let g = &c.candidate.config;
            lines.push(Line::from(format!(
                "{}  ramp RMSE {} cm",
                crate::app::text::controller_summary(g),
                f(Some(c.metrics.main.rmse), 4)
            )));
            let verdict = c.verdict();
            lines.push(Line::styled(
                format!("verdict: {}", verdict.text()),
                Style::new().fg(if verdict.qualifies {
                    Color::Green
                } else {
                    Color::Red
                }),
            ));
            c.candidate.name.clone()
        }
        None => "candidate".to_string(),
    };
    let verified = s.verification.adopted.as_ref().is_some_and(|x| x.verified);
    lines.push(Line::styled(
        app.adoption_line(),
        Style::new()
            .fg(if verified {
                Color::Green
            } else {
                Color::Yellow
            })
            .add_modifier(Modifier::BOLD),
    ));
    // The per-case results last: the least important line when the box is short.
    if let Some(r) = shown.and_then(|c| c.robust_summary()) {
        lines.push(Line::from(r));
    }
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title(title))
        .render(a.details, buf);
}
