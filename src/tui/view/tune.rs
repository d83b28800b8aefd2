//! Step 5, Tune: the z-plane root locus of the loop over the chosen gain (open-loop poles ×,
//! zeros ○, closed-loop poles ●, on the ζ/ωn grid of [`super::ViewState`]), the loop
//! analysis (stability, ultimate point ku/ωu/Pu, GM, PM in °, Ms, ramp error in cm) with the
//! plant preview beside the model's ramp RMSE (the nominal finger's ramp RMSE after the first
//! flip in cm and its hunting verdict, [`crate::app::text::plant_preview`]), and the
//! model's step and ramp responses (t in s, cm) or, after the optimiser, its trade-off curve
//! of ramp RMSE (cm) over the Ms bound. Root locus and ultimate point: docs/architecture.md
//! §3.9; PID gains §3.8.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Line as CLine, Points};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::chart::{draw_unit_circle, line_chart, unit_disc_bounds};
use super::chrome::wrapped_rows;
use super::{ViewState, not_available};
use crate::app::text::fmt_opt as f;
use crate::app::{App, Level, Step, TuneView};

/// Draw the Tune step into `area`: the root locus, the loop analysis and the model responses.
pub(super) fn render(app: &App, view: &ViewState, area: Rect, buf: &mut Buffer) {
    let Some(v) = &app.tune_view else {
        not_available(
            area,
            buf,
            Step::Tune,
            "No model yet: identify one in step 3 (or open a session with a model).",
        );
        return;
    };
    if area.height < 3 {
        return;
    }
    let wide = area.width >= 60;
    let (locus_a, right) = if wide {
        let lw = (area.height * 2 + 2).min(area.width / 2);
        let [a, b] = Layout::horizontal([Constraint::Length(lw), Constraint::Fill(1)]).areas(area);
        (a, b)
    } else {
        let [a, b] =
            Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(area);
        (a, b)
    };
    locus(view, v, locus_a, buf);
    let an = v.analysis.as_ref();
    let m = an.map(|a| &a.margins);
    let u = v.ultimate.as_ref();
    let stable = an.map(|a| a.stable);
    let mut lines = vec![
        Line::from(vec![
            Span::raw("closed loop "),
            match stable {
                Some(true) => Span::raw("stable").fg(Color::Green).bold(),
                Some(false) => Span::raw("UNSTABLE").fg(Color::Red).bold(),
                None => Span::raw("—"),
            },
            Span::raw(format!(
                "   loop type {}",
                an.map(|a| a.constants.loop_type.to_string())
                    .unwrap_or("—".into())
            )),
        ]),
        Line::from(format!(
            "ku {}  ωu {} rad/s  Pu {} s",
            f(u.map(|u| u.ku), 4),
            f(u.map(|u| u.wu), 3),
            f(u.and_then(|u| u.pu), 4)
        )),
        Line::from(format!(
            "GM {}  PM {}°  Ms {}",
            f(m.and_then(|m| m.gm), 3),
            f(m.and_then(|m| m.pm), 1),
            f(m.and_then(|m| m.ms), 3)
        )),
        // The model's prediction, then the plant preview's truth right under it.
        Line::from(format!(
            "model ramp RMSE {} cm  e_ss {} cm",
            f(v.ramp_rmse, 5),
            f(v.ramp_ess, 5)
        )),
        plant_line(app),
        Line::from(format!("gains by {}", app.tune.method)),
    ];
    if let Some(note) = app.tune_adoption_note() {
        lines.push(Line::styled(note, Style::new().fg(Color::Green)));
    }
    if let Some(e) = &v.error {
        lines.push(Line::styled(e.clone(), Style::new().fg(Color::Red)));
    }
    if !app.tradeoff.is_empty() {
        let t: Vec<String> = app
            .tradeoff
            .iter()
            .map(|(b, r)| format!("Ms≤{b:.2}:{}", f(*r, 4)))
            .collect();
        lines.push(Line::from(format!("trade-off {}", t.join(" "))));
    }
    // Rows the word-wrapped lines take inside the borders (the plant line may need two).
    let rows = wrapped_rows(&lines, right.width.saturating_sub(2));
    let info_h = rows.saturating_add(2).min(right.height);
    let [info_a, chart_a] =
        Layout::vertical([Constraint::Length(info_h), Constraint::Fill(1)]).areas(right);
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title("loop analysis"))
        .render(info_a, buf);
    if chart_a.height >= 4 {
        // Side by side where both get room for their axis labels, else one above the other.
        let [s_a, r_a] = if chart_a.width >= 50 || chart_a.height < 10 {
            Layout::horizontal([Constraint::Percentage(40), Constraint::Fill(1)]).areas(chart_a)
        } else {
            Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(chart_a)
        };
        let curve: Vec<(f64, f64)> = app
            .tradeoff
            .iter()
            .filter_map(|(b, r)| r.map(|r| (*b, r)))
            .collect();
        if curve.len() >= 2 {
            // After the optimiser: its trade-off curve, best ramp RMSE per Ms bound.
            line_chart(
                "trade-off RMSE(Ms)",
                vec![("RMSE", &curve, Color::Magenta)],
                None,
                "Ms",
                "cm",
            )
            .render(s_a, buf);
        } else {
            line_chart(
                "model step",
                vec![("y", &v.step, Color::Green)],
                None,
                "t s",
                "y",
            )
            .render(s_a, buf);
        }
        line_chart(
            "model ramp",
            vec![("r", &v.ramp_r, Color::Gray), ("y", &v.ramp_y, Color::Cyan)],
            None,
            "t s",
            "cm",
        )
        .render(r_a, buf);
    }
}

/// The plant preview's line, coloured by its level.
fn plant_line(app: &App) -> Line<'static> {
    let (level, text) = crate::app::text::plant_preview(app);
    match level {
        Level::Info => Line::from(text),
        Level::Warn => Line::styled(text, Style::new().fg(Color::Yellow)),
        Level::Error => Line::styled(text, Style::new().fg(Color::Red)),
    }
}

/// The z-plane root locus of `v` on the unit circle and the ζ/ωn grid, squared to the cells.
fn locus(view: &ViewState, v: &TuneView, area: Rect, buf: &mut Buffer) {
    let (xb, yb) = unit_disc_bounds(area, 1.25);
    let grid = &view.zeta_grid;
    let cl = v.closed_loop_poles();
    let stable = v.analysis.as_ref().is_some_and(|a| a.stable);
    // Short enough for a narrow canvas: which gain the locus varies is the first field.
    let title = format!("root locus, K = {:.4}", v.locus_k);
    Canvas::default()
        .block(Block::bordered().title(title))
        .marker(Marker::Braille)
        .x_bounds(xb)
        .y_bounds(yb)
        .paint(|ctx| {
            for c in grid {
                for w in c.windows(2) {
                    ctx.draw(&CLine::new(w[0].0, w[0].1, w[1].0, w[1].1, Color::DarkGray));
                }
            }
            draw_unit_circle(ctx, xb);
            ctx.layer();
            let colors = [
                Color::Cyan,
                Color::Magenta,
                Color::Blue,
                Color::Green,
                Color::LightRed,
            ];
            for (i, b) in v.branches.iter().enumerate() {
                ctx.draw(&Points::new(b, colors[i % colors.len()]));
            }
            ctx.layer();
            for p in &v.ol_poles {
                ctx.print(p.0, p.1, Span::raw("×").fg(Color::Red).bold());
            }
            for z in &v.ol_zeros {
                ctx.print(z.0, z.1, Span::raw("○").fg(Color::Yellow));
            }
            let c = if stable {
                Color::LightGreen
            } else {
                Color::LightRed
            };
            for p in &cl {
                ctx.print(p.0, p.1, Span::raw("●").fg(c).bold());
            }
        })
        .render(area, buf);
}
