//! Step 7, Simulate: the live ramp tracking on the finger in a 15 s window that scrolls with
//! the run, the whole record once it ended — reference r and ΔR (cm), error e = r − ΔR (cm),
//! control u (actuation units) over t in s; with the baseline on, its ΔR as dots over the
//! designed controller's line (on the designed one's scale) and its error and control in
//! charts of their own beside — the finger moving (canvas in cm), the metrics of the designed
//! controller and the baseline, and the robustness sweep's table (scrolling with its
//! selection). A run made before the controller or finger changed is marked stale. The scenario and
//! baseline are docs/architecture.md §3.10.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::widgets::{Block, Row, Table, Widget};

use super::chart::{chain_canvas, data_y_range, line_chart, window};
use super::chrome::{header_style, position, row_style, scroll_offset};
use super::not_available;
use crate::app::text;
use crate::app::{App, JobKind, Step};

/// Draw the Simulate step: the live plots and the sweep into `area`, the moving finger and
/// the metrics into `aside` (nothing there when it is too short).
pub(super) fn render(app: &App, area: Rect, aside: Rect, buf: &mut Buffer) {
    let v = &app.sim;
    if app.session.identification.model.is_none() {
        // The fields stay usable: the message goes where the plots would be.
        not_available(
            area,
            buf,
            Step::Simulate,
            "No controller yet: identify a model (step 3) and tune (step 5).",
        );
        return;
    }
    if area.height < 3 {
        return;
    }
    // While it runs: a 15 s window scrolling with the run; once it ended: the whole record.
    let running = app.job(JobKind::Simulate).is_some();
    let t_now = v.samples.last().map_or(0.0, |s| s.t);
    let (t0, t1) = if running || v.samples.is_empty() {
        ((t_now - 15.0).max(0.0), t_now.max(15.0))
    } else {
        (0.0, t_now.max(1e-3))
    };
    let base = v.baseline_on && !v.baseline_y.is_empty();
    let stale = app.sim_stale();
    let frame = if stale {
        Style::new().fg(Color::Yellow)
    } else {
        Style::new()
    };
    let sweep_h = if v.sweep.is_empty() {
        0
    } else {
        (v.sweep.len() as u16 + 3).min(area.height / 3).max(4)
    };
    let [track_a, err_a, u_a, sweep_a] = Layout::vertical([
        Constraint::Percentage(45),
        Constraint::Percentage(25),
        Constraint::Fill(1),
        Constraint::Length(sweep_h),
    ])
    .areas(area);
    let title = format!(
        "{}ramp tracking on the finger — {} {}{}",
        if stale {
            "STALE (the controller or finger changed: Run ▶ again) — "
        } else {
            ""
        },
        v.speed.name(),
        if v.paused { "paused " } else { "" },
        if v.total > 0 {
            format!("{}/{} samples", v.samples.len(), v.total)
        } else {
            String::new()
        }
    );
    // The scale is the designed controller's (and the reference's): a baseline that fails
    // is clipped, it does not flatten the other trace; it is drawn as dots.
    let (r, y) = (window(&v.r, t0, t1), window(&v.y, t0, t1));
    let mut track = line_chart(
        title,
        vec![("r", r, Color::Gray), ("ΔR", y, Color::Cyan)],
        None,
        "t s",
        "cm",
    )
    .x_range([t0, t1])
    .border_style(frame);
    if base {
        if !r.is_empty() {
            track = track.y_range(data_y_range(&[r, y]));
        }
        track = track.dotted(("baseline ΔR", window(&v.baseline_y, t0, t1), Color::Magenta));
    }
    track.render(track_a, buf);
    // Error and control: one chart each, or side by side with the baseline's on its own scale.
    let pair = |a: Rect| -> [Rect; 2] {
        if base {
            Layout::horizontal([Constraint::Percentage(50), Constraint::Fill(1)]).areas(a)
        } else {
            [a, Rect::default()]
        }
    };
    let [e_a, be_a] = pair(err_a);
    let [u_a, bu_a] = pair(u_a);
    let name = if base { " — designed" } else { "" };
    line_chart(
        format!("error e = r − ΔR (cm){name}"),
        vec![("e", window(&v.e, t0, t1), Color::Red)],
        None,
        "t s",
        "cm",
    )
    .x_range([t0, t1])
    .border_style(frame)
    .render(e_a, buf);
    line_chart(
        format!("control u{name}"),
        vec![("u", window(&v.u, t0, t1), Color::Yellow)],
        None,
        "t s",
        "u",
    )
    .x_range([t0, t1])
    .border_style(frame)
    .render(u_a, buf);
    if base {
        line_chart(
            "error e — baseline (cm)",
            vec![("e", window(&v.baseline_e, t0, t1), Color::Magenta)],
            None,
            "t s",
            "cm",
        )
        .x_range([t0, t1])
        .render(be_a, buf);
        line_chart(
            "control u — baseline",
            vec![("u", window(&v.baseline_u, t0, t1), Color::Magenta)],
            None,
            "t s",
            "u",
        )
        .x_range([t0, t1])
        .render(bu_a, buf);
    }
    if sweep_h > 0 {
        let n = v.sweep.len();
        let visible = sweep_a.height.saturating_sub(3) as usize;
        let sel = app.selected_sweep_row();
        let first = scroll_offset(sel, n, visible);
        let rows: Vec<Row> = v
            .sweep
            .iter()
            .enumerate()
            .skip(first)
            .take(visible)
            .map(|(i, r)| {
                let row = match &r.result {
                    Ok(m) => Row::new(
                        std::iter::once(r.variation.name.clone()).chain(text::sweep_cells(m)),
                    ),
                    Err(e) => Row::new(vec![r.variation.name.clone(), e.clone()]),
                };
                row.style(row_style(false, sel == Some(i)))
            })
            .collect();
        Table::new(
            rows,
            [
                Constraint::Length(18),
                Constraint::Length(6),
                Constraint::Length(9),
                Constraint::Length(8),
                Constraint::Length(7),
                Constraint::Fill(1),
            ],
        )
        .header(Row::new(text::SWEEP_HEADERS).style(header_style()))
        .block(Block::bordered().title(format!(
            "robustness sweep, {} (RMSE* after the first flip, cm)",
            position(sel, n, first, visible, "variations")
        )))
        .render(sweep_a, buf);
    }
    if aside.height < 4 {
        return;
    }
    // The finger, moving; then the metrics of the designed controller and the baseline.
    let [fing_a, met_a] =
        Layout::vertical([Constraint::Percentage(45), Constraint::Fill(1)]).areas(aside);
    let rest = &app.finger_view.rest;
    chain_canvas(
        format!("finger at t = {t_now:.2} s"),
        &[rest, &app.finger_view.at_input, &v.chain],
        rest,
        &v.chain,
        fing_a,
        buf,
    );
    let d = v.metrics.as_ref();
    let b = v.baseline.as_ref().map(|e| &e.metrics);
    let rows: Vec<Row> = text::metric_rows(d, b)
        .into_iter()
        .map(|(name, a, c)| Row::new(vec![name.to_string(), a, c]))
        .collect();
    let title = match &v.baseline_error {
        Some(e) => format!("metrics (baseline: {e})"),
        None => "metrics, cm (baseline: ARX(2,2) + ZN PI)".into(),
    };
    Table::new(
        rows,
        [
            Constraint::Length(11),
            Constraint::Length(9),
            Constraint::Fill(1),
        ],
    )
    .header(Row::new(vec!["", "designed", "baseline"]).style(Style::new().fg(Color::Cyan)))
    .block(Block::bordered().title(title))
    .render(met_a, buf);
}
