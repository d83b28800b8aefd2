//! Rendering: `impl Widget for &App` draws the whole screen from a read-only borrow.
//!
//! Layout: a stepper sidebar (✓ done, ▶ current), the current step's field list and its
//! plots, and a status line with messages and job progress. Plots are ratatui `Chart`s
//! (signals in their units: t in s, u in actuation units, ΔR in cm) and `Canvas`es (the
//! finger chain in cm, the z-plane root locus). Below [`MIN_WIDTH`]×[`MIN_HEIGHT`] only a
//! "terminal too small" message is drawn.

use ratatui::buffer::Buffer;
use ratatui::layout::{Alignment, Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line as CLine, Points};
use ratatui::widgets::{
    Axis, Block, Cell, Chart, Clear, Dataset, Gauge, GraphType, Paragraph, Row, Table, Widget, Wrap,
};

use super::keys::help_lines;
use crate::app::geometry::bounds;
use crate::app::text::{self, fmt_opt as f};
use crate::app::{App, Dialog, FieldKind, JobKind, Level, PromptTarget, Step};

/// Smallest usable terminal width.
pub const MIN_WIDTH: u16 = 40;
/// Smallest usable terminal height.
pub const MIN_HEIGHT: u16 = 12;

/// Where the parts of the screen go.
#[derive(Debug, Clone, Copy)]
pub struct Areas {
    /// Stepper.
    pub sidebar: Rect,
    /// Field list of the current step (with its border).
    pub fields: Rect,
    /// Plots and results.
    pub content: Rect,
    /// Beside the field list, for steps whose plots go below it (Identify, Validate).
    pub aside: Rect,
    /// Status line.
    pub status: Rect,
}

/// Width of the field list on wide terminals.
const FIELDS_WIDTH: u16 = 34;
/// Width of the Verify step's field list ("[ Run verification on the finger ]" in full).
const VERIFY_FIELDS_WIDTH: u16 = 38;
/// Height of the Verify step's box of the selected candidate (its gains, verdict and the
/// session controller's line).
const VERIFY_DETAILS_HEIGHT: u16 = 6;

/// The layout of a terminal of size `area` for the app's current step; None when it is too
/// small.
pub fn layout(area: Rect, app: &App) -> Option<Areas> {
    if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
        return None;
    }
    let [body, status] = Layout::vertical([Constraint::Fill(1), Constraint::Length(1)]).areas(area);
    // "▶2 Experiment ✓" is 15 characters: 17 with the border, so every ✓ shows.
    let side_w = if area.width >= 70 { 17 } else { 6 };
    let [sidebar, main] =
        Layout::horizontal([Constraint::Length(side_w), Constraint::Fill(1)]).areas(body);
    let n_fields = app.fields(app.step).len() as u16;
    let top = matches!(app.step, Step::Identify | Step::Validate | Step::Verify);
    // The Verify buttons are long; its table gets the full width below them.
    let fields_w = if app.step == Step::Verify {
        VERIFY_FIELDS_WIDTH
    } else {
        FIELDS_WIDTH
    };
    if app.step == Step::Simulate && main.width >= 66 {
        let [col, c] =
            Layout::horizontal([Constraint::Length(FIELDS_WIDTH), Constraint::Fill(1)]).areas(main);
        let [f, a] =
            Layout::vertical([Constraint::Length(n_fields + 2), Constraint::Fill(1)]).areas(col);
        return Some(Areas {
            sidebar,
            fields: f,
            content: c,
            aside: a,
            status,
        });
    }
    if n_fields == 0 {
        return Some(Areas {
            sidebar,
            fields: Rect::default(),
            content: main,
            aside: Rect::default(),
            status,
        });
    }
    if top && main.width >= 66 {
        let h = (n_fields + 2).max(5).min(main.height / 2);
        let [t, c] = Layout::vertical([Constraint::Length(h), Constraint::Fill(1)]).areas(main);
        let [f, a] =
            Layout::horizontal([Constraint::Length(fields_w), Constraint::Fill(1)]).areas(t);
        return Some(Areas {
            sidebar,
            fields: f,
            content: c,
            aside: a,
            status,
        });
    }
    let (fields, content) = if app.step == Step::Verify {
        // Two buttons: the candidate table gets the rest.
        let [f, c] =
            Layout::vertical([Constraint::Length(n_fields + 2), Constraint::Fill(1)]).areas(main);
        (f, c)
    } else if main.width >= 66 {
        let [f, c] =
            Layout::horizontal([Constraint::Length(FIELDS_WIDTH), Constraint::Fill(1)]).areas(main);
        (f, c)
    } else {
        let [f, c] =
            Layout::vertical([Constraint::Percentage(60), Constraint::Fill(1)]).areas(main);
        (f, c)
    };
    Some(Areas {
        sidebar,
        fields,
        content,
        aside: Rect::default(),
        status,
    })
}

/// Where the Verify step's parts go inside its content area (`aside` empty on narrow
/// terminals: the summary then goes above the table).
#[derive(Debug, Clone, Copy)]
struct VerifyAreas {
    /// Progress gauge while the job runs (empty otherwise).
    gauge: Rect,
    /// The summary, when it is not beside the fields.
    info: Rect,
    /// The candidate table with its border.
    table: Rect,
    /// The selected candidate's gains and verdict, and the session controller.
    details: Rect,
}

fn verify_areas(content: Rect, aside: Rect, app: &App) -> VerifyAreas {
    let gauge_h = if app.job(JobKind::Verify).is_some() && content.height >= 9 {
        3
    } else {
        0
    };
    // Narrow terminals: the summary above the table only where there is room for both.
    let info_h = if aside.width == 0 && content.height >= 16 {
        5
    } else {
        0
    };
    let details_h = if content.height.saturating_sub(gauge_h + info_h) >= 12 {
        VERIFY_DETAILS_HEIGHT
    } else {
        0
    };
    let [gauge, info, table, details] = Layout::vertical([
        Constraint::Length(gauge_h),
        Constraint::Length(info_h),
        Constraint::Fill(1),
        Constraint::Length(details_h),
    ])
    .areas(content);
    VerifyAreas {
        gauge,
        info,
        table,
        details,
    }
}

/// First candidate shown when `visible` rows fit: the selected row (or, with a field
/// selected, the recommended one) stays on screen, centred once the table scrolls.
fn verify_offset(app: &App, n: usize, visible: usize) -> usize {
    if visible == 0 || n <= visible {
        return 0;
    }
    let target = app.selected_candidate().or_else(|| {
        app.session
            .verification
            .result
            .as_ref()
            .and_then(|v| v.recommended)
    });
    target
        .unwrap_or(0)
        .saturating_sub(visible / 2)
        .min(n - visible)
}

/// The rows of the Verify step's candidate table on screen (inside its border, below the
/// header) and the index of the first candidate shown; None without a table or room.
pub fn verify_table_rows(l: &Areas, app: &App) -> Option<(Rect, usize)> {
    let v = app.session.verification.result.as_ref()?;
    let t = verify_areas(l.content, l.aside, app).table;
    if t.height < 4 || t.width < 3 {
        return None;
    }
    let rows = Rect::new(t.x + 1, t.y + 2, t.width - 2, t.height - 3);
    Some((
        rows,
        verify_offset(app, v.candidates.len(), rows.height as usize),
    ))
}

fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    )
}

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
type Series<'a> = (&'a str, &'a [(f64, f64)], Color);

/// The points of `pts` with t in [t0, t1] (pts sorted by t).
fn window(pts: &[(f64, f64)], t0: f64, t1: f64) -> &[(f64, f64)] {
    let a = pts.partition_point(|p| p.0 < t0);
    let b = pts.partition_point(|p| p.0 <= t1);
    &pts[a..b.max(a)]
}

/// A line chart of `series` (name, points, colour) with labelled axes.
fn line_chart<'a>(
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

fn not_available(area: Rect, buf: &mut Buffer, step: Step, what: &str) {
    let text = vec![
        Line::from(""),
        Line::from(format!("{} — not available yet", step.title())).bold(),
        Line::from(""),
        Line::from(what.to_string()),
    ];
    Paragraph::new(text)
        .alignment(Alignment::Center)
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title(step.title()))
        .render(area, buf);
}

impl Widget for &App {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let Some(l) = layout(area, self) else {
            Paragraph::new(vec![
                Line::from("terminal too small"),
                Line::from(format!("need at least {MIN_WIDTH}×{MIN_HEIGHT}")),
            ])
            .alignment(Alignment::Center)
            .wrap(Wrap { trim: true })
            .render(area, buf);
            return;
        };
        self.render_sidebar(l.sidebar, buf);
        self.render_status(l.status, buf);
        let content = l.content;
        if !self.fields(self.step).is_empty() {
            self.render_fields(l.fields, buf);
        }
        match self.step {
            Step::Finger => self.render_finger(content, buf),
            Step::Experiment => self.render_experiment(content, buf),
            Step::Identify => self.render_identify(content, l.aside, buf),
            Step::Validate => self.render_validate(content, l.aside, buf),
            Step::Tune => self.render_tune(content, buf),
            Step::Verify => self.render_verify(content, l.aside, buf),
            Step::Simulate => self.render_simulate(content, l.aside, buf),
            Step::Report => self.render_report(content, buf),
        }
        if self.help {
            self.render_help(area, buf);
        }
        if let Some(p) = &self.prompt {
            let listing = matches!(p.target, PromptTarget::Open | PromptTarget::SaveAs);
            let mut lines = vec![Line::from(vec![
                Span::raw(p.buffer.clone()),
                Span::raw("█").fg(Color::Yellow),
            ])];
            if listing {
                lines.push(Line::styled(
                    format!("in {}:", self.sessions_dir.display()),
                    Style::new().fg(Color::Gray),
                ));
                if self.session_files.is_empty() {
                    lines.push(Line::styled(
                        "  (no sessions yet)",
                        Style::new().fg(Color::Gray),
                    ));
                }
                for f in &self.session_files {
                    lines.push(Line::from(format!("  {}", f.display())));
                }
            }
            let h = (lines.len() as u16 + 2).min(area.height);
            let r = centered(area, area.width.saturating_sub(8).min(70), h);
            Clear.render(r, buf);
            Paragraph::new(lines)
                .block(
                    Block::bordered()
                        .title(p.title.clone())
                        .title_bottom("Enter confirm · Esc cancel")
                        .border_style(Style::new().fg(Color::Yellow)),
                )
                .render(r, buf);
        }
        if let Some(d) = &self.dialog {
            let text = match d {
                Dialog::ConfirmQuit => "Unsaved changes. Quit anyway? (y/n)".to_string(),
                Dialog::Recover(p) => format!("Recover the session from {}? (y/n)", p.display()),
            };
            let r = centered(area, (text.chars().count() as u16 + 4).min(area.width), 3);
            Clear.render(r, buf);
            Paragraph::new(text)
                .alignment(Alignment::Center)
                .block(Block::bordered().border_style(Style::new().fg(Color::Yellow)))
                .render(r, buf);
        }
    }
}

impl App {
    fn render_sidebar(&self, area: Rect, buf: &mut Buffer) {
        let narrow = area.width < 10;
        let lines: Vec<Line> = Step::ALL
            .iter()
            .map(|s| {
                let i = s.index();
                let mark = if self.done[i] { "✓" } else { " " };
                let cur = *s == self.step;
                let text = if narrow {
                    format!("{}{}", i + 1, mark)
                } else {
                    format!(
                        "{}{} {} {}",
                        if cur { "▶" } else { " " },
                        i + 1,
                        s.title(),
                        mark
                    )
                };
                let style = if cur {
                    Style::new()
                        .fg(Color::Black)
                        .bg(Color::Cyan)
                        .add_modifier(Modifier::BOLD)
                } else if self.done[i] {
                    Style::new().fg(Color::Green)
                } else {
                    Style::new()
                };
                Line::styled(text, style)
            })
            .collect();
        let title = if narrow { "" } else { "softpid" };
        Paragraph::new(lines)
            .block(Block::bordered().title(title))
            .render(area, buf);
    }

    fn render_status(&self, area: Rect, buf: &mut Buffer) {
        let color = match self.status.level {
            Level::Info => Color::White,
            Level::Warn => Color::Yellow,
            Level::Error => Color::Red,
        };
        let mut right = String::new();
        for j in &self.jobs {
            right.push_str(&format!(" {} {:>3.0}% ", j.kind.name(), 100.0 * j.progress));
        }
        if self.dirty {
            right.push_str(" [modified]");
        }
        right.push_str(" ?:help ");
        let rw = (right.chars().count() as u16).min(area.width);
        let [left_a, right_a] =
            Layout::horizontal([Constraint::Fill(1), Constraint::Length(rw)]).areas(area);
        Paragraph::new(Line::styled(
            self.status.text.clone(),
            Style::new().fg(color),
        ))
        .render(left_a, buf);
        Paragraph::new(Line::styled(
            right,
            Style::new().fg(Color::Black).bg(Color::Gray),
        ))
        .render(right_a, buf);
    }

    fn render_fields(&self, area: Rect, buf: &mut Buffer) {
        let n_fields = self.fields(self.step).len();
        // A selected table row (Identify) keeps the field list unscrolled.
        let sel = self.selected[self.step.index()];
        let sel_field = sel.min(n_fields.saturating_sub(1));
        let w = area.width.saturating_sub(2) as usize;
        let lines: Vec<Line> = self
            .fields(self.step)
            .iter()
            .enumerate()
            .map(|(i, fl)| {
                let text = match fl.kind {
                    FieldKind::Button => fl.label.to_string(),
                    _ => {
                        let lw = fl.label.chars().count();
                        let vw = fl.value.chars().count();
                        let gap = w.saturating_sub(lw + vw).max(1);
                        format!("{}{}{}", fl.label, " ".repeat(gap), fl.value)
                    }
                };
                let style = if i == sel {
                    Style::new().fg(Color::Black).bg(Color::Yellow)
                } else if fl.kind == FieldKind::Button {
                    Style::new().fg(Color::Cyan)
                } else {
                    Style::new()
                };
                Line::styled(text, style)
            })
            .collect();
        // Keep the selection visible in short areas.
        let inner_h = area.height.saturating_sub(2) as usize;
        let scroll = sel_field.saturating_sub(inner_h.saturating_sub(1));
        Paragraph::new(lines)
            .scroll((scroll as u16, 0))
            .block(Block::bordered().title(format!(
                "{} {}",
                self.step.index() + 1,
                self.step.title()
            )))
            .render(area, buf);
    }

    fn render_finger(&self, area: Rect, buf: &mut Buffer) {
        if area.height < 3 {
            return;
        }
        let v = &self.finger_view;
        let [top, bottom] =
            Layout::vertical([Constraint::Percentage(55), Constraint::Fill(1)]).areas(area);
        let (xb, yb) = bounds(&[&v.rest, &v.at_input]);
        // Cells are about twice as tall as wide: widen the x range to keep the shape.
        let aspect = (top.width as f64 / (2.0 * top.height.max(1) as f64)).max(0.1);
        let span = (yb[1] - yb[0]) * aspect;
        let cx = 0.5 * (xb[0] + xb[1]);
        let xb = [
            cx - 0.5 * span.max(xb[1] - xb[0]),
            cx + 0.5 * span.max(xb[1] - xb[0]),
        ];
        let u = self.finger.preview_u;
        Canvas::default()
            .block(
                Block::bordered()
                    .title(format!("chain at rest (grey) and at u = {u:.2} (cyan), cm")),
            )
            .marker(Marker::Braille)
            .x_bounds(xb)
            .y_bounds(yb)
            .paint(|ctx| {
                draw_chain(ctx, &v.rest, Color::DarkGray);
                ctx.layer();
                draw_chain(ctx, &v.at_input, Color::Cyan);
            })
            .render(top, buf);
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
        let d = &self.session.finger.definition;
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
        if let Some(e) = &v.error {
            lines.push(Line::styled(e.clone(), Style::new().fg(Color::Red)));
        }
        Paragraph::new(lines)
            .wrap(Wrap { trim: true })
            .block(Block::bordered().title("finger"))
            .render(info_a, buf);
    }

    fn render_experiment(&self, area: Rect, buf: &mut Buffer) {
        if area.height < 3 {
            return;
        }
        let v = &self.experiment_view;
        let running = self.job(JobKind::Experiment);
        let mut rest = area;
        if let Some(j) = running {
            let [g, r] = Layout::vertical([Constraint::Length(3), Constraint::Fill(1)]).areas(area);
            Gauge::default()
                .block(Block::bordered().title("running the experiment"))
                .gauge_style(Style::new().fg(Color::Cyan))
                .ratio(j.progress.clamp(0.0, 1.0))
                .label(format!("{:.0}% {}", 100.0 * j.progress, j.label))
                .render(g, buf);
            rest = r;
        }
        let warn_h = if v.warnings.is_empty() && v.error.is_none() {
            0
        } else {
            (v.warnings.len() as u16 + 2).min(5)
        };
        let [charts, warn_a] =
            Layout::vertical([Constraint::Fill(1), Constraint::Length(warn_h)]).areas(rest);
        if let Some(d) = &self.session.experiment.dataset {
            let [ua, ya] =
                Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(charts);
            let w = d.warmup.min(d.len());
            let u: &[(f64, f64)] = &self.dataset_view.u;
            let y: &[(f64, f64)] = &self.dataset_view.y;
            let title_u = format!("input u ({} samples, warm-up {} shaded)", d.len(), w);
            line_chart(
                &title_u,
                vec![("u", u, Color::Cyan)],
                Some(&self.dataset_view.shade_u),
                "t s",
                "u",
            )
            .render(ua, buf);
            line_chart(
                "output ΔR (cm)",
                vec![("ΔR", y, Color::Green)],
                Some(&self.dataset_view.shade_y),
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

    fn render_tune(&self, area: Rect, buf: &mut Buffer) {
        let Some(v) = &self.tune_view else {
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
            let [a, b] =
                Layout::horizontal([Constraint::Length(lw), Constraint::Fill(1)]).areas(area);
            (a, b)
        } else {
            let [a, b] =
                Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(area);
            (a, b)
        };
        self.render_locus(v, locus_a, buf);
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
            Line::from(format!("ramp e_ss {} cm", f(v.ramp_ess, 5))),
            Line::from(format!("model ramp RMSE {} cm", f(v.ramp_rmse, 5))),
            Line::from(format!("gains by {}", self.tune.method)),
        ];
        if let Some(note) = self.tune_adoption_note() {
            lines.push(Line::styled(note, Style::new().fg(Color::Green)));
        }
        if let Some(e) = &v.error {
            lines.push(Line::styled(e.clone(), Style::new().fg(Color::Red)));
        }
        if !self.tradeoff.is_empty() {
            let t: Vec<String> = self
                .tradeoff
                .iter()
                .map(|(b, r)| format!("Ms≤{b:.2}:{}", f(*r, 4)))
                .collect();
            lines.push(Line::from(format!("trade-off {}", t.join(" "))));
        }
        let info_h = (lines.len() as u16 + 2).min(right.height);
        let [info_a, chart_a] =
            Layout::vertical([Constraint::Length(info_h), Constraint::Fill(1)]).areas(right);
        Paragraph::new(lines)
            .wrap(Wrap { trim: true })
            .block(Block::bordered().title("loop analysis"))
            .render(info_a, buf);
        if chart_a.height >= 4 {
            let [s_a, r_a] = Layout::horizontal([Constraint::Percentage(40), Constraint::Fill(1)])
                .areas(chart_a);
            let curve: Vec<(f64, f64)> = self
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

    fn render_verify(&self, area: Rect, aside: Rect, buf: &mut Buffer) {
        let s = &self.session;
        if s.identification.model.is_none() || s.experiment.dataset.is_none() {
            not_available(
                area.union(aside),
                buf,
                Step::Verify,
                "No model yet: run the experiment (step 2), identify a model (step 3) and tune (step 5); then every candidate runs on the finger here.",
            );
            return;
        }
        let a = verify_areas(area, aside, self);
        let ver = s.verification.result.as_ref();
        // The summary: what the step does, or the recommendation.
        let mut info: Vec<Line> = Vec::new();
        match ver {
            None => info.push(Line::from(
                "no candidate table yet: Enter on [Run verification on the finger]",
            )),
            Some(v) => {
                match v.recommended() {
                    Some(c) => {
                        info.push(
                            Line::from(format!("★ {}", c.candidate.name))
                                .fg(Color::Green)
                                .bold(),
                        );
                        info.push(Line::from(format!(
                            "RMSE* {} cm after the 1st flip",
                            f(Some(c.metrics.after_first_flip.rmse), 4)
                        )));
                    }
                    None => info.push(
                        Line::from("no candidate qualifies on the finger")
                            .fg(Color::Red)
                            .bold(),
                    ),
                }
                let q = v.candidates.iter().filter(|c| c.qualifies()).count();
                info.push(Line::from(format!(
                    "{q} of {} qualify on the finger{}",
                    v.candidates.len(),
                    if v.skipped.is_empty() {
                        String::new()
                    } else {
                        format!("; {} designs not made", v.skipped.len())
                    }
                )));
            }
        }
        let info_area = if aside.width > 0 { aside } else { a.info };
        Paragraph::new(info)
            .wrap(Wrap { trim: true })
            .block(
                Block::bordered().title(if ver.is_some_and(|v| v.recommended.is_some()) {
                    "plant verification: recommended"
                } else {
                    "plant verification"
                }),
            )
            .render(info_area, buf);
        if let Some(j) = self.job(JobKind::Verify)
            && a.gauge.height > 0
        {
            Gauge::default()
                .block(
                    Block::bordered().title("running every candidate on the finger (Esc cancels)"),
                )
                .gauge_style(Style::new().fg(Color::Cyan))
                .ratio(j.progress.clamp(0.0, 1.0))
                .label(format!("{:.0}% {}", 100.0 * j.progress, j.label))
                .render(a.gauge, buf);
        }
        let Some(v) = ver else {
            if self.job(JobKind::Verify).is_none() {
                let text = vec![
                    Line::from(""),
                    Line::from("The plant verification").bold(),
                    Line::from(""),
                    Line::from(
                        "Every candidate design (Ziegler–Nichols and Tyreus–Luyben PID + extra integrator on the model and its order-table neighbours, stiffened copies, the optimised and robust designs, the ARX baseline, each also with integrator dead-bands) and your Tune controller run on the nonlinear finger: the thesis ramp (0.1 cm/s, flips every 5 s), a 10 s hold and a 0.25 cm step.",
                    ),
                    Line::from(""),
                    Line::from(
                        "A candidate qualifies when it is stable on its design model and on the finger, does not hunt in the hold and survives the step; the recommended one (★) has the lowest ramp RMSE after the first flip. Enter on a row adopts it as the session's controller.",
                    ),
                    Line::from(""),
                    Line::styled(self.adoption_line(), Style::new().fg(Color::Yellow)),
                ];
                Paragraph::new(text)
                    .wrap(Wrap { trim: true })
                    .block(Block::bordered().title("candidates"))
                    .render(a.table.union(a.details), buf);
            }
            return;
        };
        let adopted = s.verification.adopted.as_ref().and_then(|x| x.candidate);
        let sel = self.selected_candidate();
        let n = v.candidates.len();
        let visible = a.table.height.saturating_sub(3) as usize;
        // Below ~70 columns: name, RMSE* and verdict only (the full row is in the box below).
        let narrow = a.table.width < 70;
        let first = verify_offset(self, n, visible);
        let name_w = v
            .candidates
            .iter()
            .map(|c| c.candidate.name.chars().count())
            .max()
            .unwrap_or(9)
            .clamp(9, 34) as u16;
        let model_w = v
            .candidates
            .iter()
            .map(|c| c.candidate.model.chars().count())
            .max()
            .unwrap_or(5)
            .clamp(5, 12) as u16;
        let rows: Vec<Row> = v
            .candidates
            .iter()
            .enumerate()
            .skip(first)
            .take(visible)
            .map(|(i, c)| {
                let m = &c.metrics;
                let mut mark = String::new();
                mark.push(if v.recommended == Some(i) { '★' } else { ' ' });
                mark.push(if adopted == Some(i) { '✔' } else { ' ' });
                let verdict = c.verdict();
                let verdict_style = if verdict.qualifies {
                    Style::new().fg(Color::Green)
                } else {
                    Style::new().fg(Color::Red)
                };
                let verdict_cell = Cell::from(verdict.text()).style(verdict_style);
                let rmse = Cell::from(f(Some(m.after_first_flip.rmse), 4));
                let cells = if narrow {
                    vec![
                        Cell::from(mark),
                        Cell::from(c.candidate.name.clone()),
                        rmse,
                        verdict_cell,
                    ]
                } else {
                    vec![
                        Cell::from(mark),
                        Cell::from(c.candidate.name.clone()),
                        Cell::from(c.candidate.model.clone()),
                        rmse,
                        Cell::from(f(m.hold_ptp(), 4)),
                        Cell::from(
                            m.hold
                                .filter(|_| m.hunting())
                                .map_or("—".to_string(), |h| format!("{:.2}", h.freq_y_hz)),
                        ),
                        Cell::from(if m.step_ok() { "ok" } else { "fails" }),
                        verdict_cell,
                    ]
                };
                let mut style = Style::new();
                if v.recommended == Some(i) {
                    style = style.fg(Color::Green).add_modifier(Modifier::BOLD);
                }
                if sel == Some(i) {
                    style = Style::new().fg(Color::Black).bg(Color::Yellow);
                }
                Row::new(cells).style(style)
            })
            .collect();
        let header = Row::new(if narrow {
            vec!["", "candidate", "RMSE*", "verdict"]
        } else {
            vec![
                "",
                "candidate",
                "model",
                "RMSE*",
                "hold pp",
                "hunt",
                "step",
                "verdict",
            ]
        })
        .style(Style::new().fg(Color::Cyan).add_modifier(Modifier::BOLD));
        let widths = if narrow {
            vec![
                Constraint::Length(2),
                Constraint::Fill(2),
                Constraint::Length(6),
                Constraint::Fill(1),
            ]
        } else {
            vec![
                Constraint::Length(2),
                Constraint::Length(name_w),
                Constraint::Length(model_w),
                Constraint::Length(6),
                Constraint::Length(7),
                Constraint::Length(4),
                Constraint::Length(5),
                Constraint::Fill(1),
            ]
        };
        let pos = match sel {
            Some(i) => format!("{} of {n} candidates", i + 1),
            None => format!("{n} candidates"),
        };
        Table::new(rows, widths)
            .header(header)
            .column_spacing(1)
            .block(Block::bordered().title(format!(
                "{pos} (★ recommended, ✔ adopted; RMSE*: ramp after 1st flip, cm)"
            )))
            .render(a.table, buf);
        if a.details.height < 3 {
            return;
        }
        // The selected (else the recommended) row in full, and the session's controller.
        let shown = sel.or(v.recommended).and_then(|i| v.candidates.get(i));
        let mut lines: Vec<Line> = Vec::new();
        let title = match shown {
            Some(c) => {
                let g = &c.candidate.config;
                lines.push(Line::from(format!(
                    "{}  ramp RMSE {} cm",
                    crate::app::text::controller_summary(g),
                    f(Some(c.metrics.main.rmse), 4)
                )));
                let verdict = c.verdict();
                lines.push(Line::styled(
                    format!("verdict: {}", verdict.text()),
                    Style::new().fg(if verdict.qualifies {
                        Color::Green
                    } else {
                        Color::Red
                    }),
                ));
                c.candidate.name.clone()
            }
            None => "candidate".to_string(),
        };
        let verified = s.verification.adopted.as_ref().is_some_and(|x| x.verified);
        lines.push(Line::styled(
            self.adoption_line(),
            Style::new()
                .fg(if verified {
                    Color::Green
                } else {
                    Color::Yellow
                })
                .add_modifier(Modifier::BOLD),
        ));
        Paragraph::new(lines)
            .wrap(Wrap { trim: true })
            .block(Block::bordered().title(title))
            .render(a.details, buf);
    }

    fn render_locus(&self, v: &crate::app::TuneView, area: Rect, buf: &mut Buffer) {
        let yb = [-1.25, 1.25];
        let aspect = (area.width.saturating_sub(2) as f64
            / (2.0 * area.height.saturating_sub(2).max(1) as f64))
            .max(0.2);
        let xb = [-1.25 * aspect.max(1.0), 1.25 * aspect.max(1.0)];
        let yb = if aspect < 1.0 {
            [yb[0] / aspect, yb[1] / aspect]
        } else {
            yb
        };
        let grid = &self.zeta_grid;
        let cl = v.closed_loop_poles();
        let stable = v.analysis.as_ref().is_some_and(|a| a.stable);
        let title = format!(
            "root locus: {} (K = {:.4})",
            self.tune.locus_gain.name(),
            v.locus_k
        );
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
                ctx.draw(&CLine::new(xb[0], 0.0, xb[1], 0.0, Color::DarkGray));
                ctx.draw(&Circle::new(0.0, 0.0, 1.0, Color::White));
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

    fn render_identify(&self, area: Rect, aside: Rect, buf: &mut Buffer) {
        // Beside the fields (wide terminals): progress, the recommendation and its reason.
        let mut info: Vec<Line> = Vec::new();
        if let Some(j) = self.job(JobKind::Identify) {
            info.push(Line::styled(
                format!("running {:.0}% — {}", 100.0 * j.progress, j.label),
                Style::new().fg(Color::Cyan),
            ));
        }
        match (
            &self.session.experiment.dataset,
            &self.session.identification.order_table,
        ) {
            (None, _) => info.push(Line::from("no dataset yet: run the experiment (step 2)")),
            (Some(_), None) => info.push(Line::from(
                "Enter on [Run identification] fits the order table",
            )),
            (Some(_), Some(t)) => {
                if let Some(r) = &t.recommended {
                    info.push(
                        Line::from(format!("recommended n = {} ★", r.n))
                            .fg(Color::Green)
                            .bold(),
                    );
                    info.push(Line::from(r.reason.clone()));
                }
                info.push(Line::from(text::table_settings(t)));
                if let Some(n) = self.chosen_order {
                    info.push(Line::from(format!(
                        "chosen model: n = {n} (Enter on a row to change)"
                    )));
                }
            }
        }
        let (info_area, table_area) = if aside.width > 0 {
            (aside, area)
        } else {
            let h = (info.len() as u16 + 2).min(area.height / 2);
            let [a, b] = Layout::vertical([Constraint::Length(h), Constraint::Fill(1)]).areas(area);
            (a, b)
        };
        Paragraph::new(info)
            .wrap(Wrap { trim: true })
            .block(Block::bordered().title("order selection"))
            .render(info_area, buf);
        let Some(t) = &self.session.identification.order_table else {
            return;
        };
        let sel = self.selected[Step::Identify.index()];
        let start = self.identify_rows_start();
        let rec = t.recommended.as_ref().map(|r| r.n);
        let st = |x: Option<crate::ident::order_table::Stat>, p: usize| f(x.map(|s| s.mean), p);
        let yn = |b: bool| if b { "yes" } else { "no" };
        let rows: Vec<Row> = t
            .rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let mut picks = String::new();
                for (k, n) in [
                    ("A", r.picks.aic),
                    ("B", r.picks.bic),
                    ("F", r.picks.fpe),
                    ("V", r.picks.val_fit),
                ] {
                    if n > 0 {
                        picks.push_str(&format!("{k}{n}"));
                    }
                }
                let mark = if Some(r.n) == rec { "★" } else { " " };
                let cells = vec![
                    Cell::from(format!("{mark}{}", r.n)),
                    Cell::from(format!("{}/{}/{}/{}", r.na, r.nb, r.nc, r.nk)),
                    Cell::from(st(r.aic, 0)),
                    Cell::from(st(r.bic, 0)),
                    Cell::from(f(r.fpe.map(|s| s.mean * 1e6), 3)),
                    Cell::from(f(r.rmse.map(|s| s.mean * 1e3), 3)),
                    Cell::from(st(r.fit, 1)),
                    Cell::from(st(r.val_fit, 1)),
                    Cell::from(yn(r.stable)),
                    Cell::from(r.cancellations.to_string()),
                    Cell::from(yn(r.white)),
                    Cell::from(picks),
                ];
                let mut style = Style::new();
                if Some(r.n) == rec {
                    style = style.fg(Color::Green).add_modifier(Modifier::BOLD);
                }
                if start + i == sel {
                    style = Style::new().fg(Color::Black).bg(Color::Yellow);
                }
                Row::new(cells).style(style)
            })
            .collect();
        let header = Row::new(vec![
            "n",
            "na/nb/nc/nk",
            "AIC",
            "BIC",
            "FPE e-6",
            "RMSE mcm",
            "fit %",
            "val %",
            "stable",
            "canc",
            "white",
            "picks",
        ])
        .style(Style::new().fg(Color::Cyan).add_modifier(Modifier::BOLD));
        let widths = [
            Constraint::Length(3),
            Constraint::Length(11),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(8),
            Constraint::Length(6),
            Constraint::Length(6),
            Constraint::Length(6),
            Constraint::Length(4),
            Constraint::Length(5),
            Constraint::Fill(1),
        ];
        Table::new(rows, widths)
            .header(header)
            .column_spacing(1)
            .block(Block::bordered().title(format!(
                "order table ({:?}; ★ recommended; picks: trials choosing it by AIC/BIC/FPE/val fit)",
                t.structure
            )))
            .render(table_area, buf);
    }

    fn render_validate(&self, area: Rect, aside: Rect, buf: &mut Buffer) {
        let (Some(v), Some(m)) = (&self.validate_view, &self.session.identification.model) else {
            not_available(
                area.union(aside),
                buf,
                Step::Validate,
                "No model yet: run the identification in step 3.",
            );
            return;
        };
        let mut info: Vec<Line> = Vec::new();
        if let Some(r) = &v.report {
            info.push(Line::from(format!(
                "{} rows {}..{}: fit {} %  RMSE {} cm  stable {}  whiteness Q = {:.1} ({})",
                if v.fresh {
                    "fresh data"
                } else {
                    "estimation data (no split)"
                },
                r.start,
                r.end,
                f(r.scores.fit, 1),
                f(Some(r.scores.rmse), 5),
                if r.stable { "yes" } else { "no" },
                r.whiteness.q,
                if r.whiteness.white {
                    "white"
                } else {
                    "not white"
                }
            )));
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
        let aspect = (pz_a.width.saturating_sub(2) as f64
            / (2.0 * pz_a.height.saturating_sub(2).max(1) as f64))
            .max(0.2);
        let (xb, yb) = if aspect >= 1.0 {
            ([-1.3 * aspect, 1.3 * aspect], [-1.3, 1.3])
        } else {
            ([-1.3, 1.3], [-1.3 / aspect, 1.3 / aspect])
        };
        Canvas::default()
            .block(Block::bordered().title("poles × zeros ○"))
            .marker(Marker::Braille)
            .x_bounds(xb)
            .y_bounds(yb)
            .paint(|ctx| {
                ctx.draw(&CLine::new(xb[0], 0.0, xb[1], 0.0, Color::DarkGray));
                ctx.draw(&Circle::new(0.0, 0.0, 1.0, Color::White));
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
        line_chart(
            "Bode |G| dB",
            vec![("dB", &v.mag, Color::Cyan)],
            None,
            "log ω",
            "dB",
        )
        .render(mag_a, buf);
        line_chart(
            "phase °",
            vec![("deg", &v.phase, Color::Magenta)],
            None,
            "log ω",
            "deg",
        )
        .render(ph_a, buf);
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
            type Pts = Vec<(f64, f64)>;
            let band = |c: &[(f64, f64)], b: f64| -> (Pts, Pts) {
                let (lo, hi) = (
                    c.first().map_or(0.0, |p| p.0),
                    c.last().map_or(1.0, |p| p.0),
                );
                (vec![(lo, b), (hi, b)], vec![(lo, -b), (hi, -b)])
            };
            let (a_hi, a_lo) = band(&v.acf, r.acf.bound);
            let (c_hi, c_lo) = band(&v.ccf, r.ccf.bound);
            let acf_title = format!("residual ACF ({} outside)", r.acf.outside);
            line_chart(
                &acf_title,
                vec![
                    ("acf", &v.acf, Color::Cyan),
                    ("99%", &a_hi, Color::Red),
                    ("", &a_lo, Color::Red),
                ],
                None,
                "lag",
                "",
            )
            .render(acf_a, buf);
            let ccf_title = format!("input–residual CCF ({} outside)", r.ccf.outside);
            line_chart(
                &ccf_title,
                vec![
                    ("ccf", &v.ccf, Color::Green),
                    ("99%", &c_hi, Color::Red),
                    ("", &c_lo, Color::Red),
                ],
                None,
                "lag",
                "",
            )
            .render(ccf_a, buf);
        }
    }

    fn render_simulate(&self, area: Rect, aside: Rect, buf: &mut Buffer) {
        let v = &self.sim;
        if self.session.identification.model.is_none() {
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
                    Ok(m) => Row::new(
                        std::iter::once(r.variation.name.clone()).chain(text::sweep_cells(m)),
                    ),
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
        let rest = &self.finger_view.rest;
        let (xb, yb) = bounds(&[rest, &self.finger_view.at_input, &v.chain]);
        let aspect = (fing_a.width as f64 / (2.0 * fing_a.height.max(1) as f64)).max(0.1);
        let span = ((yb[1] - yb[0]) * aspect).max(xb[1] - xb[0]);
        let cx = 0.5 * (xb[0] + xb[1]);
        Canvas::default()
            .block(Block::bordered().title(format!("finger at t = {t_now:.2} s")))
            .marker(Marker::Braille)
            .x_bounds([cx - 0.5 * span, cx + 0.5 * span])
            .y_bounds(yb)
            .paint(|ctx| {
                draw_chain(ctx, rest, Color::DarkGray);
                ctx.layer();
                draw_chain(ctx, &v.chain, Color::Cyan);
            })
            .render(fing_a, buf);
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

    fn render_report(&self, area: Rect, buf: &mut Buffer) {
        let s = &self.session;
        let sum = self.session_summary();
        let mut lines = vec![
            Line::from(format!("session  {}", s.name)).bold(),
            Line::from(format!("file     {}", sum.saved)),
            Line::from(format!("autosave {}", self.autosave.path().display())),
            Line::from(""),
            Line::from(format!("finger     {}", s.finger.definition.name)),
            Line::from(format!("dataset    {}", sum.dataset)),
            Line::from(format!("model      {}", sum.model)),
            Line::from(format!("controller {}", sum.controller)),
            Line::from(""),
        ];
        if self.exports.is_empty() {
            lines.push(Line::styled(
                "nothing exported yet",
                Style::new().fg(Color::Gray),
            ));
        } else {
            lines.push(Line::from("exported:"));
            for e in &self.exports {
                lines.push(Line::from(format!("  {e}")));
            }
        }
        lines.push(Line::from(""));
        lines.push(Line::from(format!(
            "sessions in {}:",
            self.sessions_dir.display()
        )));
        if self.session_files.is_empty() {
            lines.push(Line::styled("  (none)", Style::new().fg(Color::Gray)));
        }
        for f in &self.session_files {
            lines.push(Line::from(format!("  {}", f.display())));
        }
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(Block::bordered().title("session and exports"))
            .render(area, buf);
    }

    fn render_help(&self, area: Rect, buf: &mut Buffer) {
        let lines_v = help_lines(self.step);
        let h = (lines_v.len() as u16 + 2).min(area.height);
        let w = area.width.saturating_sub(4).min(78);
        let r = centered(area, w, h);
        Clear.render(r, buf);
        let kw = lines_v
            .iter()
            .map(|l| l.0.chars().count())
            .max()
            .unwrap_or(10);
        let lines: Vec<Line> = lines_v
            .iter()
            .map(|(k, d)| {
                Line::from(vec![
                    Span::raw(format!("{k:<kw$}  ")).fg(Color::Yellow),
                    Span::raw(*d),
                ])
            })
            .collect();
        Paragraph::new(lines)
            .block(
                Block::bordered()
                    .title(format!("keys — {} (Esc closes)", self.step.title()))
                    .border_style(Style::new().fg(Color::Cyan)),
            )
            .render(r, buf);
    }
}

/// Fix the x range of a chart (for the scrolling live window).
fn fixed_x(c: Chart<'_>, t0: f64, t1: f64) -> Chart<'_> {
    c.x_axis(
        Axis::default()
            .title("t s")
            .bounds([t0, t1])
            .labels(axis_labels(t0, t1, 1))
            .style(Style::new().fg(Color::Gray)),
    )
}

fn draw_chain(ctx: &mut Context<'_>, pts: &[(f64, f64)], color: Color) {
    for w in pts.windows(2) {
        ctx.draw(&CLine::new(w[0].0, w[0].1, w[1].0, w[1].1, color));
    }
    ctx.draw(&Points::new(pts, color));
}
