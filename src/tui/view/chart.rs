//! Chart helpers shared by the step views: a line chart with labelled axes over the data's
//! range ([`line_chart`]), its axes, the time window of a scrolling plot ([`window`],
//! [`fixed_x`]), the finger chain on a canvas ([`chain_canvas`]) and the unit circle of a
//! z-plane canvas ([`unit_disc_bounds`], [`draw_unit_circle`]). Points are
//! (x, y) in the signals' units (docs/architecture.md §3.1: t in s, u in actuation units, ΔR
//! and the chain in cm).

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line as CLine, Points};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Widget};

use crate::app::geometry::bounds;

/// Three labels (low, middle, high) of an axis from `lo` to `hi` with `prec` decimals.
fn axis_labels(lo: f64, hi: f64, prec: usize) -> Vec<Line<'static>> {
    vec![
        Line::from(format!("{lo:.prec$}")),
        Line::from(format!("{:.prec$}", 0.5 * (lo + hi))),
        Line::from(format!("{hi:.prec$}")),
    ]
}

/// Min and max of the y values of several series, padded by 5 % (at least ±tiny).
fn y_range(sets: &[&[(f64, f64)]]) -> [f64; 2] {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in sets.iter().flat_map(|s| s.iter()) {
        if p.1.is_finite() {
            lo = lo.min(p.1);
            hi = hi.max(p.1);
        }
    }
    if !lo.is_finite() {
        return [0.0, 1.0];
    }
    let pad = ((hi - lo) * 0.05).max(1e-6 * hi.abs().max(1.0));
    [lo - pad, hi + pad]
}

/// Min and max of the x values of several series ([0, 1] when empty or a single x).
fn x_range(sets: &[&[(f64, f64)]]) -> [f64; 2] {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in sets.iter().flat_map(|s| s.iter()) {
        lo = lo.min(p.0);
        hi = hi.max(p.0);
    }
    if !lo.is_finite() || hi <= lo {
        return [0.0, 1.0];
    }
    [lo, hi]
}

/// One named series of a chart: name, points, colour.
pub(super) type Series<'a> = (&'a str, &'a [(f64, f64)], Color);

/// The points of `pts` with t in [t0, t1] (pts sorted by t).
pub(super) fn window(pts: &[(f64, f64)], t0: f64, t1: f64) -> &[(f64, f64)] {
    let a = pts.partition_point(|p| p.0 < t0);
    let b = pts.partition_point(|p| p.0 <= t1);
    &pts[a..b.max(a)]
}

/// A line chart of `series` (name, points, colour) with labelled axes.
pub(super) fn line_chart<'a>(
    title: &'a str,
    series: Vec<Series<'a>>,
    shade: Option<&'a [(f64, f64)]>,
    x_title: &'a str,
    y_title: &'a str,
) -> Chart<'a> {
    let sets: Vec<&[(f64, f64)]> = series.iter().map(|s| s.1).collect();
    let xr = x_range(&sets);
    let yr = y_range(&sets);
    let mut ds = Vec::new();
    if let Some(s) = shade {
        ds.push(
            Dataset::default()
                .marker(Marker::Braille)
                .graph_type(GraphType::Bar)
                .style(Style::new().fg(Color::DarkGray))
                .data(s),
        );
    }
    for (name, pts, c) in series {
        ds.push(
            Dataset::default()
                .name(name)
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(c))
                .data(pts),
        );
    }
    Chart::new(ds)
        .block(Block::bordered().title(title))
        .x_axis(axis(x_title, xr, 1))
        .y_axis(axis(y_title, yr, 3))
        .legend_position(Some(ratatui::widgets::LegendPosition::TopRight))
}

/// Fix the x range of a chart (for the scrolling live window).
pub(super) fn fixed_x(c: Chart<'_>, t0: f64, t1: f64) -> Chart<'_> {
    c.x_axis(axis("t s", [t0, t1], 1))
}

/// A grey axis titled `title` over `bounds`, labelled at its ends and middle with `prec`
/// decimals.
fn axis(title: &str, bounds: [f64; 2], prec: usize) -> Axis<'_> {
    Axis::default()
        .title(title)
        .bounds(bounds)
        .labels(axis_labels(bounds[0], bounds[1], prec))
        .style(Style::new().fg(Color::Gray))
}

/// The finger chain at rest (grey) and `moving` (cyan) on a bordered canvas titled `title`
/// over `area`, with the bounds of the chains in `fit` (cm) widened to the cells' aspect so the
/// shape is kept (cells are about twice as tall as wide).
pub(super) fn chain_canvas(
    title: String,
    fit: &[&[(f64, f64)]],
    rest: &[(f64, f64)],
    moving: &[(f64, f64)],
    area: Rect,
    buf: &mut Buffer,
) {
    let (xb, yb) = bounds(fit);
    let aspect = (area.width as f64 / (2.0 * area.height.max(1) as f64)).max(0.1);
    let span = ((yb[1] - yb[0]) * aspect).max(xb[1] - xb[0]);
    let cx = 0.5 * (xb[0] + xb[1]);
    Canvas::default()
        .block(Block::bordered().title(title))
        .marker(Marker::Braille)
        .x_bounds([cx - 0.5 * span, cx + 0.5 * span])
        .y_bounds(yb)
        .paint(|ctx| {
            draw_chain(ctx, rest, Color::DarkGray);
            ctx.layer();
            draw_chain(ctx, moving, Color::Cyan);
        })
        .render(area, buf);
}

/// The finger chain `pts` (joint positions, cm) as a polyline with its joints marked.
fn draw_chain(ctx: &mut Context<'_>, pts: &[(f64, f64)], color: Color) {
    for w in pts.windows(2) {
        ctx.draw(&CLine::new(w[0].0, w[0].1, w[1].0, w[1].1, color));
    }
    ctx.draw(&Points::new(pts, color));
}

/// Canvas bounds (x, y) of the z-plane square `[-r, r]²` stretched along the longer side of
/// the canvas inside its border, so the unit circle is drawn round.
pub(super) fn unit_disc_bounds(area: Rect, r: f64) -> ([f64; 2], [f64; 2]) {
    let aspect = (area.width.saturating_sub(2) as f64
        / (2.0 * area.height.saturating_sub(2).max(1) as f64))
        .max(0.2);
    if aspect >= 1.0 {
        ([-r * aspect, r * aspect], [-r, r])
    } else {
        ([-r, r], [-r / aspect, r / aspect])
    }
}

/// The real axis across `xb` (dark grey) and the unit circle (white) of a z-plane canvas.
pub(super) fn draw_unit_circle(ctx: &mut Context<'_>, xb: [f64; 2]) {
    ctx.draw(&CLine::new(xb[0], 0.0, xb[1], 0.0, Color::DarkGray));
    ctx.draw(&Circle::new(0.0, 0.0, 1.0, Color::White));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_disc_bounds_stretch_the_longer_side_only() {
        // 42×12 cells: 40×10 inside the border, twice as wide as tall in cells' aspect.
        let (xb, yb) = unit_disc_bounds(Rect::new(0, 0, 42, 12), 1.25);
        assert_eq!((xb, yb), ([-2.5, 2.5], [-1.25, 1.25]));
        let (xb, yb) = unit_disc_bounds(Rect::new(0, 0, 12, 12), 1.0);
        assert_eq!(xb, [-1.0, 1.0]);
        assert!((yb[1] - 2.0).abs() < 1e-12 && yb[0] == -yb[1]);
    }

    #[test]
    fn window_keeps_the_points_in_the_time_range() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 0.0)).collect();
        assert_eq!(window(&pts, 2.5, 5.0), &pts[3..6]);
        assert!(window(&pts, 20.0, 30.0).is_empty());
    }
}
