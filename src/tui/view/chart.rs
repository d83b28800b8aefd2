//! Chart helpers shared by the step views: a line chart with labelled axes over the data's
//! range or a fixed one ([`line_chart`], labels chosen for the area it is drawn in, with
//! digits enough to differ), the time window of a scrolling plot ([`window`]), the finger chain on a canvas ([`chain_canvas`]) and the unit circle of a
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

/// The labels of an axis from `lo` to `hi` at `count` evenly spaced points (1 to 3), with at
/// least `prec` decimals and as many more (up to 6) as it takes for neighbours to differ
/// (a span of 0.002 at 0.01 is labelled 0.010 / 0.011 / 0.012, never 0.01 / 0.01 / 0.01).
fn axis_labels(lo: f64, hi: f64, prec: usize, count: usize) -> Vec<String> {
    let at = |i: usize| match count {
        0 | 1 => lo,
        _ => lo + (hi - lo) * i as f64 / (count - 1) as f64,
    };
    let fmt = |p: usize| -> Vec<String> {
        (0..count.max(1))
            .map(|i| {
                let s = format!("{:.p$}", at(i));
                // "-0.000" reads as a sign error.
                if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
                    s[1..].to_string()
                } else {
                    s
                }
            })
            .collect()
    };
    let mut p = prec;
    let mut labels = fmt(p);
    while p < 6 && labels.windows(2).any(|w| w[0] == w[1]) {
        p += 1;
        labels = fmt(p);
    }
    labels
}

/// How many labels (3, 2 or 1) of about `label_w` characters fit along `length` cells
/// (a space between neighbours).
fn label_count(length: u16, label_w: usize) -> usize {
    let l = length as usize;
    if l >= 3 * (label_w + 1) {
        3
    } else if l >= 2 * (label_w + 1) {
        2
    } else {
        1
    }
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

/// A line chart of named series with labelled axes, as a widget: the axes' ranges come from
/// the data unless fixed ([`LineChart::x_range`], [`LineChart::y_range`]), and the labels
/// are chosen when it is drawn, for the area it gets (as many as fit, with digits enough to
/// differ).
pub(super) struct LineChart<'a> {
    title: Line<'a>,
    series: Vec<Series<'a>>,
    /// Series drawn as sparse dots (a second controller over the first, told apart by style).
    dotted: Vec<Series<'a>>,
    shade: Option<&'a [(f64, f64)]>,
    x_title: &'a str,
    y_title: &'a str,
    x: Option<[f64; 2]>,
    y: Option<[f64; 2]>,
    border: Style,
}

/// A line chart of `series` (name, points, colour) with labelled axes.
pub(super) fn line_chart<'a>(
    title: impl Into<Line<'a>>,
    series: Vec<Series<'a>>,
    shade: Option<&'a [(f64, f64)]>,
    x_title: &'a str,
    y_title: &'a str,
) -> LineChart<'a> {
    LineChart {
        title: title.into(),
        series,
        dotted: Vec::new(),
        shade,
        x_title,
        y_title,
        x: None,
        y: None,
        border: Style::new(),
    }
}

impl<'a> LineChart<'a> {
    /// Fix the x range (the scrolling live window, or the whole record).
    pub(super) fn x_range(mut self, r: [f64; 2]) -> Self {
        self.x = Some(r);
        self
    }

    /// Fix the y range (points outside are clipped).
    pub(super) fn y_range(mut self, r: [f64; 2]) -> Self {
        self.y = Some(r);
        self
    }

    /// Add a series drawn as dots (every few samples), distinct from the solid lines.
    pub(super) fn dotted(mut self, s: Series<'a>) -> Self {
        self.dotted.push(s);
        self
    }

    /// Style of the border and title (a stale result is drawn in yellow).
    pub(super) fn border_style(mut self, s: Style) -> Self {
        self.border = s;
        self
    }
}

/// The y range of the points of `sets` (padded by 5 %).
pub(super) fn data_y_range(sets: &[&[(f64, f64)]]) -> [f64; 2] {
    y_range(sets)
}

impl Widget for LineChart<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let sets: Vec<&[(f64, f64)]> = self.series.iter().map(|s| s.1).collect();
        let xr = self.x.unwrap_or_else(|| x_range(&sets));
        let yr = self.y.unwrap_or_else(|| {
            let mut all = sets.clone();
            all.extend(self.dotted.iter().map(|s| s.1));
            y_range(&all)
        });
        // Y labels first: their width takes from the x axis.
        let rows = area.height.saturating_sub(3);
        let y_probe = axis_labels(yr[0], yr[1], 3, 3);
        let y_w = y_probe.iter().map(|l| l.chars().count()).max().unwrap_or(1);
        let y_labels = axis_labels(yr[0], yr[1], 3, label_count(rows * 2, 1).max(2));
        let cols = area.width.saturating_sub(3 + y_w as u16);
        let x_probe = axis_labels(xr[0], xr[1], 1, 3);
        let x_w = x_probe.iter().map(|l| l.chars().count()).max().unwrap_or(1);
        let x_labels = axis_labels(xr[0], xr[1], 1, label_count(cols, x_w));
        // Sparse dots: about one per two cells across.
        let dotted: Vec<(Series, Vec<(f64, f64)>)> = self
            .dotted
            .iter()
            .map(|s| {
                let step = (s.1.len() / (cols as usize / 2).max(1)).max(1);
                (*s, s.1.iter().step_by(step).copied().collect())
            })
            .collect();
        let mut ds = Vec::new();
        if let Some(s) = self.shade {
            ds.push(
                Dataset::default()
                    .marker(Marker::Braille)
                    .graph_type(GraphType::Bar)
                    .style(Style::new().fg(Color::DarkGray))
                    .data(s),
            );
        }
        for (name, pts, c) in &self.series {
            ds.push(
                Dataset::default()
                    .name(*name)
                    .marker(Marker::Braille)
                    .graph_type(GraphType::Line)
                    .style(Style::new().fg(*c))
                    .data(pts),
            );
        }
        for ((name, _, c), pts) in &dotted {
            ds.push(
                Dataset::default()
                    .name(format!("{name} (dots)"))
                    .marker(Marker::Dot)
                    .graph_type(GraphType::Scatter)
                    .style(Style::new().fg(*c))
                    .data(pts),
            );
        }
        Chart::new(ds)
            .block(
                Block::bordered()
                    .title(self.title)
                    .border_style(self.border),
            )
            .x_axis(axis(self.x_title, xr, x_labels))
            .y_axis(axis(self.y_title, yr, y_labels))
            .legend_position(Some(ratatui::widgets::LegendPosition::TopRight))
            .render(area, buf);
    }
}

/// A grey axis titled `title` over `bounds` with `labels` spread along it.
fn axis(title: &str, bounds: [f64; 2], labels: Vec<String>) -> Axis<'_> {
    Axis::default()
        .title(title)
        .bounds(bounds)
        .labels(labels.into_iter().map(Line::from).collect::<Vec<_>>())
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
    fn axis_labels_get_digits_until_neighbours_differ() {
        assert_eq!(
            axis_labels(0.0100, 0.0120, 3, 3),
            ["0.010", "0.011", "0.012"]
        );
        assert_eq!(
            axis_labels(0.0100, 0.0102, 3, 3),
            ["0.0100", "0.0101", "0.0102"]
        );
        assert_eq!(axis_labels(0.0, 15.3, 1, 2), ["0.0", "15.3"]);
        assert_eq!(axis_labels(-0.0001, 1.0, 3, 1), ["0.000"]);
    }

    #[test]
    fn label_count_drops_the_middle_label_when_three_do_not_fit() {
        assert_eq!(label_count(30, 4), 3);
        assert_eq!(label_count(12, 4), 2);
        assert_eq!(label_count(5, 4), 1);
    }

    #[test]
    fn window_keeps_the_points_in_the_time_range() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 0.0)).collect();
        assert_eq!(window(&pts, 2.5, 5.0), &pts[3..6]);
        assert!(window(&pts, 20.0, 30.0).is_empty());
    }
}
