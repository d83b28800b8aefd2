//! Step 7, Simulate: the live ramp tracking on the finger in a 15 s window that scrolls with
//! the run — reference r and ΔR (cm), error e = r − ΔR (cm), control u (actuation units) over
//! t in s, with the baseline overlaid — the finger moving (canvas in cm), the metrics of the
//! designed controller and the baseline, and the robustness sweep's table. The scenario and
//! baseline are docs/architecture.md §3.10.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::widgets::{Block, Row, Table, Widget};

use super::chart::{chain_canvas, fixed_x, line_chart, window};
use super::not_available;
use crate::app::text;
use crate::app::{App, Step};

/// Draw the Simulate step: the live plots and the sweep into `area`, the moving finger and
/// the metrics into `aside` (nothing there when it is too short).
pub(super) fn render(app: &App, area: Rect, aside: Rect, buf: &mut Buffer) {
    let v = &app.sim;
    if app.session.identification.model.is_none() {
        not_available(
            area.union(aside),
            buf,
            Step::Simulate,
            "No controller yet: identify a model (step 3) and tune (step 5).",
        );
        return;
    }
    if area.height < 3 {
        return;
    }
    // A 15 s window that scrolls with the run.
    let t_now = v.samples.last().map_or(0.0, |s| s.t);
    let (t0, t1) = ((t_now - 15.0).max(0.0), t_now.max(15.0));
    let base = v.baseline_on && !v.baseline_y.is_empty();
    let sweep_h = if v.sweep.is_empty() {
        0
    } else {
        (v.sweep.len() as u16 + 3).min(area.height / 3)
    };
    let [track_a, err_a, u_a, sweep_a] = Layout::vertical([
        Constraint::Percentage(45),
        Constraint::Percentage(25),
        Constraint::Fill(1),
        Constraint::Length(sweep_h),
    ])
    .areas(area);
    let title = format!(
        "ramp tracking on the finger — {} {}{}",
        v.speed.name(),
        if v.paused { "paused " } else { "" },
        if v.total > 0 {
            format!("{}/{} samples", v.samples.len(), v.total)
        } else {
            String::new()
        }
    );
    let mut series = vec![
        ("r", window(&v.r, t0, t1), Color::Gray),
        ("ΔR", window(&v.y, t0, t1), Color::Cyan),
    ];
    if base {
        series.push(("baseline", window(&v.baseline_y, t0, t1), Color::Magenta));
    }
    fixed_x(line_chart(&title, series, None, "t s", "cm"), t0, t1).render(track_a, buf);
    let mut series = vec![("e", window(&v.e, t0, t1), Color::Red)];
    if base {
        series.push(("baseline e", window(&v.baseline_e, t0, t1), Color::Magenta));
    }
    fixed_x(
        line_chart("error e = r − ΔR (cm)", series, None, "t s", "cm"),
        t0,
        t1,
    )
    .render(err_a, buf);
    fixed_x(
        line_chart(
            "control u",
            vec![("u", window(&v.u, t0, t1), Color::Yellow)],
            None,
            "t s",
            "u",
        ),
        t0,
        t1,
    )
    .render(u_a, buf);
    if sweep_h > 0 {
        let rows: Vec<Row> = v
            .sweep
            .iter()
            .map(|r| match &r.result {
                Ok(m) => {
                    Row::new(std::iter::once(r.variation.name.clone()).chain(text::sweep_cells(m)))
                }
                Err(e) => Row::new(vec![r.variation.name.clone(), e.clone()]),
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
        .header(Row::new(text::SWEEP_HEADERS).style(Style::new().fg(Color::Cyan)))
        .block(Block::bordered().title("robustness sweep (RMSE* after the first flip, cm)"))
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
