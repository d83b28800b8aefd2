//! Chart helpers shared by the step views: a line chart with labelled axes over the data's
//! range ([`line_chart`]), its axis labels and ranges, the time window of a scrolling plot
//! ([`window`], [`fixed_x`]) and the finger chain on a canvas ([`draw_chain`]). Points are
//! (x, y) in the signals' units (docs/architecture.md §3.1: t in s, u in actuation units, ΔR
//! and the chain in cm).

use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::canvas::{Context, Line as CLine, Points};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType};

/// Three labels (low, middle, high) of an axis from `lo` to `hi` with `prec` decimals.
pub(super) fn axis_labels(lo: f64, hi: f64, prec: usize) -> Vec<Line<'static>> {
    vec![
        Line::from(format!("{lo:.prec$}")),
        Line::from(format!("{:.prec$}", 0.5 * (lo + hi))),
        Line::from(format!("{hi:.prec$}")),
    ]
}

/// Min and max of the y values of several series, padded by 5 % (at least ±tiny).
pub(super) fn y_range(sets: &[&[(f64, f64)]]) -> [f64; 2] {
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
pub(super) fn x_range(sets: &[&[(f64, f64)]]) -> [f64; 2] {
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
        .x_axis(
            Axis::default()
                .title(x_title)
                .bounds(xr)
                .labels(axis_labels(xr[0], xr[1], 1))
                .style(Style::new().fg(Color::Gray)),
        )
        .y_axis(
            Axis::default()
                .title(y_title)
                .bounds(yr)
                .labels(axis_labels(yr[0], yr[1], 3))
                .style(Style::new().fg(Color::Gray)),
        )
        .legend_position(Some(ratatui::widgets::LegendPosition::TopRight))
}

/// Fix the x range of a chart (for the scrolling live window).
pub(super) fn fixed_x(c: Chart<'_>, t0: f64, t1: f64) -> Chart<'_> {
    c.x_axis(
        Axis::default()
            .title("t s")
            .bounds([t0, t1])
            .labels(axis_labels(t0, t1, 1))
            .style(Style::new().fg(Color::Gray)),
    )
}

/// The finger chain `pts` (joint positions, cm) as a polyline with its joints marked.
pub(super) fn draw_chain(ctx: &mut Context<'_>, pts: &[(f64, f64)], color: Color) {
    for w in pts.windows(2) {
        ctx.draw(&CLine::new(w[0].0, w[0].1, w[1].0, w[1].1, color));
    }
    ctx.draw(&Points::new(pts, color));
}
