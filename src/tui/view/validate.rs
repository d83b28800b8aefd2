//! Step 4, Validate: the chosen model on the validation data — its fit (%), RMSE (cm),
//! stability and whiteness; the pole-zero map in the unit circle, the Bode magnitude (dB) and
//! phase (°) over log ω, the coefficients ± their standard deviation, and the residual ACF and
//! input–residual CCF with their 99 % bounds. Models are docs/architecture.md §3.5.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::Canvas;
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::chart::{Series, draw_unit_circle, line_chart, unit_disc_bounds};
use super::not_available;
use crate::app::text::fmt_opt as f;
use crate::app::{App, Step};

/// Draw the Validate step: the plots into `area`, the validation summary into `aside` (or
/// above the plots when `aside` is empty).
pub(super) fn render(app: &App, area: Rect, aside: Rect, buf: &mut Buffer) {
    let (Some(v), Some(m)) = (&app.validate_view, &app.session.identification.model) else {
        not_available(
            area,
            buf,
            Step::Validate,
            "No model yet: run the identification in step 3.",
        );
        return;
    };
    let mut info: Vec<Line> = Vec::new();
    if let Some(line) = crate::app::text::validation_summary(v) {
        info.push(Line::from(line));
    }
    if let Some(e) = &v.error {
        info.push(Line::styled(e.clone(), Style::new().fg(Color::Red)));
    }
    let (info_a, rest) = if aside.width > 0 {
        (aside, area)
    } else {
        let [a, b] = Layout::vertical([Constraint::Length(4), Constraint::Fill(1)]).areas(area);
        (a, b)
    };
    Paragraph::new(info)
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title("validation"))
        .render(info_a, buf);
    if rest.height < 4 {
        return;
    }
    let [top, bottom] =
        Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(rest);
    let [pz_a, bode_a, coef_a] = Layout::horizontal([
        Constraint::Length((top.height * 2 + 2).min(top.width / 3)),
        Constraint::Fill(1),
        Constraint::Length(30.min(top.width / 3)),
    ])
    .areas(top);
    // Pole-zero map in the unit circle.
    let pz = v.report.as_ref().map(|r| &r.pole_zero);
    let (xb, yb) = unit_disc_bounds(pz_a, 1.3);
    Canvas::default()
        .block(Block::bordered().title("poles × zeros ○"))
        .marker(Marker::Braille)
        .x_bounds(xb)
        .y_bounds(yb)
        .paint(|ctx| {
            draw_unit_circle(ctx, xb);
            ctx.layer();
            if let Some(pz) = pz {
                for z in &pz.zeros {
                    ctx.print(z.re, z.im, Span::raw("○").fg(Color::Yellow));
                }
                for z in &pz.noise_zeros {
                    ctx.print(z.re, z.im, Span::raw("◦").fg(Color::Magenta));
                }
                for p in &pz.poles {
                    ctx.print(p.re, p.im, Span::raw("×").fg(Color::Red).bold());
                }
            }
        })
        .render(pz_a, buf);
    let [mag_a, ph_a] =
        Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(bode_a);
    for (title, unit, pts, color, at) in [
        ("Bode |G| dB", "dB", &v.mag, Color::Cyan, mag_a),
        ("phase °", "deg", &v.phase, Color::Magenta, ph_a),
    ] {
        line_chart(title, vec![(unit, pts, color)], None, "log ω", unit).render(at, buf);
    }
    // Coefficients ± standard deviation.
    let sd = m.std.as_ref();
    let mut lines = Vec::new();
    let mut coef = |name: &str, vals: &[f64], std: Option<&Vec<f64>>, skip_first: bool| {
        for (i, x) in vals.iter().enumerate() {
            if skip_first && i == 0 {
                continue;
            }
            let s = std.and_then(|s| s.get(i)).copied();
            lines.push(Line::from(format!("{name}{i} {x:>+10.5} ± {}", f(s, 5))));
        }
    };
    coef("a", &m.a, sd.map(|s| &s.a), true);
    coef("b", &m.b, sd.map(|s| &s.b), false);
    coef("c", &m.c, sd.map(|s| &s.c), true);
    Paragraph::new(lines)
        .block(Block::bordered().title(format!("coefficients (nk = {})", m.nk)))
        .render(coef_a, buf);
    // Residual correlations with their 99 % bounds.
    let [acf_a, ccf_a] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Fill(1)]).areas(bottom);
    if let Some(r) = &v.report {
        for (title, name, pts, corr, color, at) in [
            ("residual ACF", "acf", &v.acf, &r.acf, Color::Cyan, acf_a),
            (
                "input–residual CCF",
                "ccf",
                &v.ccf,
                &r.ccf,
                Color::Green,
                ccf_a,
            ),
        ] {
            let title = format!("{title} ({} outside)", corr.outside);
            correlation_chart(&title, (name, pts, color), corr.bound, at, buf);
        }
    }
}

/// A correlation `series` over the lag with its ±`bound` (the 99 % band) as two red lines
/// across the lags shown.
fn correlation_chart(title: &str, series: Series<'_>, bound: f64, area: Rect, buf: &mut Buffer) {
    let c = series.1;
    let (lo, hi) = (
        c.first().map_or(0.0, |p| p.0),
        c.last().map_or(1.0, |p| p.0),
    );
    let upper = [(lo, bound), (hi, bound)];
    let lower = [(lo, -bound), (hi, -bound)];
    line_chart(
        title,
        vec![
            series,
            ("99%", &upper, Color::Red),
            ("", &lower, Color::Red),
        ],
        None,
        "lag",
        "",
    )
    .render(area, buf);
}
