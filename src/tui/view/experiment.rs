//! Step 2, Experiment: before a run, the PRBS design's input u (actuation units over t in s)
//! and its excitation spectrum (dB over f in Hz); after it, the measured u and output ΔR (cm)
//! with the warm-up rows shaded; the experiment job's progress and the design checks' warnings.
//! The PRBS design is docs/architecture.md §3.7.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::chart::line_chart;
use super::chrome::job_gauge;
use crate::app::{App, JobKind};

/// Draw the Experiment step into `area`: the job gauge, the design or measured signals and
/// the design checks.
pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    if area.height < 3 {
        return;
    }
    let v = &app.experiment_view;
    let running = app.job(JobKind::Experiment);
    let mut rest = area;
    if let Some(j) = running {
        let [g, r] = Layout::vertical([Constraint::Length(3), Constraint::Fill(1)]).areas(area);
        job_gauge("running the experiment", j).render(g, buf);
        rest = r;
    }
    let warn_h = if v.warnings.is_empty() && v.error.is_none() {
        0
    } else {
        (v.warnings.len() as u16 + 2).min(5)
    };
    let [charts, warn_a] =
        Layout::vertical([Constraint::Fill(1), Constraint::Length(warn_h)]).areas(rest);
    if let Some(d) = &app.session.experiment.dataset {
        let [ua, ya] =
            Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(charts);
        let w = d.warmup.min(d.len());
        let u: &[(f64, f64)] = &app.dataset_view.u;
        let y: &[(f64, f64)] = &app.dataset_view.y;
        let title_u = format!("input u ({} samples, warm-up {} shaded)", d.len(), w);
        line_chart(
            title_u,
            vec![("u", u, Color::Cyan)],
            Some(&app.dataset_view.shade_u),
            "t s",
            "u",
        )
        .render(ua, buf);
        line_chart(
            "output ΔR (cm)",
            vec![("ΔR", y, Color::Green)],
            Some(&app.dataset_view.shade_y),
            "t s",
            "ΔR",
        )
        .render(ya, buf);
    } else {
        let [ua, sa] =
            Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(charts);
        line_chart(
            "design preview: input u",
            vec![("u", &v.input, Color::Cyan)],
            None,
            "t s",
            "u",
        )
        .render(ua, buf);
        let spec: &[(f64, f64)] = &v.spectrum_db;
        line_chart(
            "excitation spectrum (dB)",
            vec![("PSD dB", spec, Color::Magenta)],
            None,
            "f Hz",
            "dB",
        )
        .render(sa, buf);
    }
    if warn_h > 0 {
        let mut lines: Vec<Line> = v
            .warnings
            .iter()
            .map(|w| Line::styled(format!("⚠ {w}"), Style::new().fg(Color::Yellow)))
            .collect();
        if let Some(e) = &v.error {
            lines.insert(0, Line::styled(e.clone(), Style::new().fg(Color::Red)));
        }
        Paragraph::new(lines)
            .wrap(Wrap { trim: true })
            .block(Block::bordered().title("design checks"))
            .render(warn_a, buf);
    }
}
