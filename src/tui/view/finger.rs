//! Step 1, Finger: the finger chain at rest and at the preview input u (a canvas in cm, widened
//! to keep its shape), its static map ΔR(u) (ΔR in cm over u in actuation units) and the
//! definition's summary (links, first modes in Hz, ΔR at u). The chain model is
//! docs/architecture.md §3.4, ΔR §3.3.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::chart::{chain_canvas, line_chart};
use crate::app::App;
use crate::app::text::fmt_opt as f;

/// Draw the Finger step into `area`: the chain canvas, the static map and the summary.
pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    if area.height < 3 {
        return;
    }
    let v = &app.finger_view;
    let [top, bottom] =
        Layout::vertical([Constraint::Percentage(55), Constraint::Fill(1)]).areas(area);
    let u = app.finger.preview_u;
    chain_canvas(
        format!("chain at rest (grey) and at u = {u:.2} (cyan), cm"),
        &[&v.rest, &v.at_input],
        &v.rest,
        &v.at_input,
        top,
        buf,
    );
    let [map_a, info_a] =
        Layout::horizontal([Constraint::Percentage(60), Constraint::Fill(1)]).areas(bottom);
    line_chart(
        "static map ΔR(u)",
        vec![("ΔR cm", &v.static_map, Color::Green)],
        None,
        "u",
        "ΔR",
    )
    .render(map_a, buf);
    let d = &app.session.finger.definition;
    let mut lines = vec![
        Line::from(d.name.clone()).bold(),
        Line::from(format!("N = {} links", d.links.count)),
        Line::from(format!(
            "modes: {} Hz",
            v.modes_hz
                .iter()
                .take(3)
                .map(|m| format!("{m:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
        Line::from(format!("ΔR at u: {} cm", f(v.delta_r_at_input, 3))),
    ];
    lines.extend(v.short.iter().map(|l| Line::from(l.clone())));
    if let Some(e) = &v.error {
        lines.push(Line::styled(e.clone(), Style::new().fg(Color::Red)));
    }
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title("finger"))
        .render(info_a, buf);
}
