//! Report figures as SVG, drawn with plotters' SVG backend (no system fonts: text is
//! written as SVG `<text>` and laid out with plotters' built-in size estimate).
//!
//! A [`Figure`] is one or more stacked [`Panel`]s sharing a width; each panel has its own
//! axes, axis titles with units, and series (lines, markers) with a legend. Logarithmic
//! frequency axes are drawn as log10 of the value with `10^k` tick labels.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// A solid line.
    Line,
    /// A dashed line.
    Dashed,
    /// × markers.
    Cross,
    /// ○ markers.
    Circle,
    /// Filled ● markers.
    Dot,
}

/// One data series of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// (x, y) points in data units (x already log10 on a log axis).
    pub points: Vec<(f64, f64)>,
    /// Colour index into the palette.
    pub color: usize,
    /// Drawing style.
    pub style: Style,
}

impl Series {
    /// A line from points.
    pub fn line(label: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            style: Style::Line,
        }
    }

    /// A series with another style.
    pub fn styled(mut self, style: Style) -> Self {
        self.style = style;
        self
    }
}

/// One set of axes.
#[derive(Debug, Clone)]
pub struct Panel {
    /// x-axis title with unit.
    pub x_desc: String,
    /// y-axis title with unit.
    pub y_desc: String,
    /// The x axis is log10 of the quantity (ticks labelled 10^k).
    pub x_log: bool,
    /// Same scale on both axes (pole–zero maps, root loci).
    pub equal: bool,
    /// Data.
    pub series: Vec<Series>,
    /// Horizontal reference lines (y value, colour).
    pub hlines: Vec<(f64, usize)>,
    /// Vertical reference lines (x value, colour).
    pub vlines: Vec<(f64, usize)>,
    /// Fixed x range (data units); `None`: fitted to the data. Lines are clipped at its
    /// edges and markers outside it are not drawn.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (data units); `None`: fitted to the data.
    pub y_range: Option<(f64, f64)>,
    /// Title drawn above the panel (empty: none).
    pub title: String,
}

impl Panel {
    /// An empty panel with axis titles.
    pub fn new(x_desc: &str, y_desc: &str) -> Self {
        Self {
            x_desc: x_desc.into(),
            y_desc: y_desc.into(),
            x_log: false,
            equal: false,
            series: Vec::new(),
            hlines: Vec::new(),
            vlines: Vec::new(),
            x_range: None,
            y_range: None,
            title: String::new(),
        }
    }

    /// The same panel with a title above it.
    pub fn titled(mut self, title: &str) -> Self {
        self.title = title.into();
        self
    }

    /// Add a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
}

/// A figure: a title, panels on a grid of `columns` columns (filled row by row) and a size
/// in px.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title drawn at the top.
    pub title: String,
    /// Panels, row by row (top to bottom with one column).
    pub panels: Vec<Panel>,
    /// Width, px.
    pub width: u32,
    /// Height of one row of panels, px.
    pub panel_height: u32,
    /// Panels per row (0 and 1: stacked).
    pub columns: usize,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(127, 127, 127),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn range(vals: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    if hi - lo < 1e-12 * hi.abs().max(1e-12) {
        let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return Some((lo - pad, hi + pad));
    }
    let pad = 0.05 * (hi - lo);
    Some((lo - pad, hi + pad))
}

fn tick(v: f64) -> String {
    let a = v.abs();
    // Round-off around zero (6.9e-18) reads as 0.
    if a < 1e-12 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn log_tick(v: f64) -> String {
    let p = 10f64.powf(v);
    if (v - v.round()).abs() < 1e-9 {
        tick(p)
    } else {
        String::new()
    }
}

type DrawResult = Result<(), String>;

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
    top: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let xs = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .chain(p.vlines.iter().map(|v| v.0));
    let ys = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .chain(p.hlines.iter().map(|v| v.0));
    let (mut x0, mut x1) = p.x_range.or_else(|| range(xs)).unwrap_or((0.0, 1.0));
    let (mut y0, mut y1) = p.y_range.or_else(|| range(ys)).unwrap_or((0.0, 1.0));
    if p.equal {
        let (w, h) = area.dim_in_pixel();
        let (pw, ph) = (
            f64::from(w.saturating_sub(80)).max(1.0),
            f64::from(h.saturating_sub(70)).max(1.0),
        );
        let sx = (x1 - x0) / pw;
        let sy = (y1 - y0) / ph;
        let s = sx.max(sy);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        x0 = cx - 0.5 * s * pw;
        x1 = cx + 0.5 * s * pw;
        y0 = cy - 0.5 * s * ph;
        y1 = cy + 0.5 * s * ph;
    }
    let e = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut b = ChartBuilder::on(area);
    b.margin(8).x_label_area_size(42).y_label_area_size(64);
    if !top.is_empty() {
        b.caption(top, ("sans-serif", 15));
    }
    let mut chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?;
    let xf = |v: &f64| if p.x_log { log_tick(*v) } else { tick(*v) };
    let yf = |v: &f64| tick(*v);
    chart
        .configure_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .x_labels(if p.x_log { 40 } else { 8 })
        .y_labels(6)
        .axis_desc_style(("sans-serif", 14))
        .label_style(("sans-serif", 12))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(e)?;
    for &(y, c) in &p.hlines {
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, y), (x1, y)],
                6,
                4,
                color(c).stroke_width(1),
            ))
            .map_err(e)?;
    }
    for &(x, c) in &p.vlines {
        chart
            .draw_series(DashedLineSeries::new(
                [(x, y0), (x, y1)],
                6,
                4,
                color(c).stroke_width(1),
            ))
            .map_err(e)?;
    }
    let bx = (x0, x1, y0, y1);
    let inside = |q: &(f64, f64)| {
        q.0.is_finite() && q.1.is_finite() && q.0 >= x0 && q.0 <= x1 && q.1 >= y0 && q.1 <= y1
    };
    let mut legend = false;
    for s in &p.series {
        let c = color(s.color);
        let pts = s.points.iter().copied().filter(inside);
        let anno = match s.style {
            Style::Line | Style::Dashed => {
                // One polyline per run of finite points, cut at the panel's edges.
                let runs = polylines(&s.points, bx);
                let mut last = None;
                for run in runs {
                    last = Some(if s.style == Style::Line {
                        chart
                            .draw_series(LineSeries::new(run, c.stroke_width(2)))
                            .map_err(e)?
                    } else {
                        chart
                            .draw_series(DashedLineSeries::new(run, 8, 5, c.stroke_width(2)))
                            .map_err(e)?
                    });
                }
                match last {
                    Some(a) => a,
                    None => chart
                        .draw_series(LineSeries::new(std::iter::empty(), c.stroke_width(2)))
                        .map_err(e)?,
                }
            }
            Style::Cross => chart
                .draw_series(pts.map(|q| Cross::new(q, 6, c.stroke_width(2))))
                .map_err(e)?,
            Style::Circle => chart
                .draw_series(pts.map(|q| Circle::new(q, 5, c.stroke_width(2))))
                .map_err(e)?,
            Style::Dot => chart
                .draw_series(pts.map(|q| Circle::new(q, 4, c.filled())))
                .map_err(e)?,
        };
        if !s.label.is_empty() {
            legend = true;
            let style = s.style;
            anno.label(s.label.as_str()).legend(
                move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                    match style {
                        Style::Line | Style::Dashed => {
                            PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                                .into_dyn()
                        }
                        Style::Cross => Cross::new((x + 9, y), 5, c.stroke_width(2)).into_dyn(),
                        Style::Circle => Circle::new((x + 9, y), 5, c.stroke_width(2)).into_dyn(),
                        Style::Dot => Circle::new((x + 9, y), 4, c.filled()).into_dyn(),
                    }
                },
            );
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 12))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// The polylines of `points` inside the box (x0, x1, y0, y1): a non-finite point breaks the
/// line, and each segment is clipped to the box (Liang–Barsky), so a line that leaves the box
/// ends at its edge and a new one starts where it comes back.
fn polylines(
    points: &[(f64, f64)],
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let clip = |a: (f64, f64), b: (f64, f64)| -> Option<((f64, f64), (f64, f64))> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-dx, a.0 - x0),
            (dx, x1 - a.0),
            (-dy, a.1 - y0),
            (dy, y1 - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        (t0 <= t1).then_some((
            (a.0 + t0 * dx, a.1 + t0 * dy),
            (a.0 + t1 * dx, a.1 + t1 * dy),
        ))
    };
    let fin = |q: &(f64, f64)| q.0.is_finite() && q.1.is_finite();
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut flush = |cur: &mut Vec<(f64, f64)>| {
        if cur.len() > 1 {
            out.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        if !(fin(&a) && fin(&b)) {
            flush(&mut cur);
            continue;
        }
        match clip(a, b) {
            Some((ca, cb)) => {
                if cur.last() != Some(&ca) {
                    flush(&mut cur);
                    cur.push(ca);
                }
                cur.push(cb);
                if cb != b {
                    flush(&mut cur);
                }
            }
            None => flush(&mut cur),
        }
    }
    flush(&mut cur);
    out
}

/// Render a figure to an SVG document.
pub fn render(f: &Figure) -> Result<String, String> {
    let cols = f.columns.max(1);
    let n = f.panels.len().max(1).div_ceil(cols);
    let height = f.panel_height * n as u32 + 30;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (f.width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let style =
            TextStyle::from(("sans-serif", 18).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        root.draw_text(&f.title, &style, (f.width as i32 / 2, 6))
            .map_err(|e| e.to_string())?;
        let body = root.margin(30, 0, 0, 0);
        let areas = body.split_evenly((n, cols));
        for (p, a) in f.panels.iter().zip(&areas) {
            draw_panel(a, p, &p.title)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

/// The unit circle as a line series (for pole–zero maps and root loci).
pub fn unit_circle(color: usize) -> Series {
    let pts = (0..=256)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * k as f64 / 256.0;
            (t.cos(), t.sin())
        })
        .collect();
    Series {
        label: "unit circle".into(),
        points: pts,
        color,
        style: Style::Dashed,
    }
}
