//! The egui desktop window (`softpid gui`, cargo feature `gui`): a second face on the same
//! [`App`] core as the terminal UI — the same state, the same [`Action`]s, the same jobs.
//!
//! Layout: a top bar (session, save, help, quit), the eight steps in a left panel, one
//! central panel per step (`finger`, `experiment`, `identify` for Identify and Validate,
//! `tune`, `verify`, `simulate`, `report`), and the status line with the running jobs at the bottom.
//! Each frame first drains the jobs ([`Action::Tick`]), then renders from `&App` while
//! collecting the actions the user's clicks and edits ask for, and applies them after the
//! frame's drawing: state never changes while drawing. Jobs run on worker threads and wake
//! the window with every message they send (the app's [`crate::app::Waker`]), so it repaints
//! when a job reports progress and a job never blocks a frame.
//!
//! View-only state lives in [`ViewState`]: text being typed into a field, slider ranges, the
//! pole being dragged on the root locus, a pending file dialog. Numbers follow the app's
//! units (ΔR in cm, t in s, gains of the parallel PID).

mod experiment;
mod finger;
mod identify;
mod report;
mod simulate;
mod tune;
mod verify;
mod widgets;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use egui::{Color32, RichText};

use crate::app::{Action, App, Dialog, FieldId, Level, PromptTarget, Step};

/// Repaint period while a job runs (the live simulation's frame).
pub const FRAME: Duration = Duration::from_millis(40);

/// How `softpid gui` starts the window.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Save a PNG of the window and quit (the README screenshots).
    pub screenshot: Option<Screenshot>,
}

/// A screenshot of the window to save after a delay, then quit.
#[derive(Debug, Clone)]
pub struct Screenshot {
    /// PNG file to write.
    pub path: PathBuf,
    /// Seconds after the first frame.
    pub delay_s: f64,
}

/// Open the window on `app` and run until the user closes it.
///
/// # Errors
/// When no window or OpenGL context can be created (no display, no GL driver).
pub fn run(app: App, opts: RunOptions) -> eframe::Result<()> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("softpid")
            .with_inner_size([1280.0, 860.0])
            .with_min_inner_size([900.0, 600.0]),
        ..eframe::NativeOptions::default()
    };
    eframe::run_native(
        "softpid",
        native,
        Box::new(move |_cc| {
            let mut gui = GuiApp::new(app);
            gui.screenshot = opts.screenshot.map(ScreenshotPlan::new);
            Ok(Box::new(gui))
        }),
    )
}

/// The window: the app core plus view-only state.
pub struct GuiApp {
    /// The shared workflow core (the only place state that matters lives).
    pub app: App,
    /// View-only state.
    pub view: ViewState,
    screenshot: Option<ScreenshotPlan>,
    closing: bool,
    fonts_ready: bool,
}

/// View-only state: nothing here is saved or shared with the core.
#[derive(Debug, Default)]
pub struct ViewState {
    /// Text typed into number fields, while they have the keyboard focus.
    edits: HashMap<FieldId, String>,
    /// Text of the open prompt's box (None: no prompt was open last frame).
    prompt_text: Option<String>,
    /// Upper ends of the gain sliders, fixed while a slider is dragged.
    slider_max: HashMap<FieldId, f64>,
    /// The root-locus branch of the closed-loop pole being dragged.
    drag_branch: Option<usize>,
    /// A view of the root-locus plot to switch to on the next frame.
    locus_view: Option<egui_plot::PlotBounds>,
    /// Screen transform of the root-locus plot, from the last frame.
    locus_transform: Option<egui_plot::PlotTransform>,
    /// A file dialog running on its own thread: its answer arrives here.
    file_dialog: Option<Receiver<Option<PathBuf>>>,
    /// The help window is open.
    help: bool,
    /// The candidate row the Verify table last scrolled to (it scrolls when the selection
    /// moves, not on every frame).
    verify_scrolled: Option<usize>,
}

struct ScreenshotPlan {
    path: PathBuf,
    delay: Duration,
    started: Option<Instant>,
    result: Option<Receiver<Result<(), String>>>,
}

impl ScreenshotPlan {
    fn new(s: Screenshot) -> Self {
        Self {
            path: s.path,
            delay: Duration::from_secs_f64(s.delay_s),
            started: None,
            result: None,
        }
    }
}

impl GuiApp {
    /// The window on `app`.
    pub fn new(mut app: App) -> Self {
        // The core's greeting names the terminal's keys; say the window's instead.
        if app.status.text.starts_with("Welcome") {
            app.say(
                Level::Info,
                "Welcome: click a step on the left, type values into the fields and press Enter; Help lists the controls",
            );
        }
        Self {
            app,
            view: ViewState::default(),
            screenshot: None,
            closing: false,
            fonts_ready: false,
        }
    }

    /// Screen positions of the closed-loop poles on the root-locus plot as last drawn (for
    /// tests and scripts that drag them).
    pub fn pole_screen_positions(&self) -> Vec<egui::Pos2> {
        let Some(v) = &self.app.tune_view else {
            return Vec::new();
        };
        v.closed_loop_poles()
            .into_iter()
            .filter_map(|(re, im)| self.locus_screen_pos(re, im))
            .collect()
    }

    /// Screen position of the z-plane point `re + j·im` on the root-locus plot as last
    /// drawn; None before the Tune step was shown.
    pub fn locus_screen_pos(&self, re: f64, im: f64) -> Option<egui::Pos2> {
        self.view
            .locus_transform
            .as_ref()
            .map(|t| t.position_from_point(&egui_plot::PlotPoint::new(re, im)))
    }

    /// The z-plane region the root-locus plot showed last frame.
    pub fn locus_bounds(&self) -> Option<egui_plot::PlotBounds> {
        self.view.locus_transform.as_ref().map(|t| *t.bounds())
    }

    /// One frame: drain the jobs, draw from `&App`, then apply what the user asked for.
    /// The very first frame only installs the fonts (they apply from the next frame on).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        if !self.fonts_ready {
            self.fonts_ready = true;
            install_fonts(ui.ctx());
            // Jobs wake the window with each message: it repaints when a job reports.
            let ctx = ui.ctx().clone();
            self.app.waker = crate::app::Waker::new(move || ctx.request_repaint());
            ui.ctx().request_repaint();
            return;
        }
        self.app.apply(Action::Tick);
        let mut out: Vec<Action> = Vec::new();
        self.poll_file_dialog(&mut out);
        let browse;
        {
            let app = &self.app;
            let view = &mut self.view;
            egui::Panel::top("softpid-top").show(ui, |ui| top_bar(ui, app, view, &mut out));
            egui::Panel::bottom("softpid-status").show(ui, |ui| status_bar(ui, app, &mut out));
            egui::Panel::left("softpid-steps")
                .resizable(false)
                .exact_size(150.0)
                .show(ui, |ui| step_list(ui, app, &mut out));
            browse = modals(ui, app, view, &mut out);
            egui::CentralPanel::default().show(ui, |ui| {
                let mut s = widgets::StepUi {
                    app,
                    view: &mut *view,
                    out: &mut out,
                };
                match app.step {
                    Step::Finger => finger::show(ui, &mut s),
                    Step::Experiment => experiment::show(ui, &mut s),
                    Step::Identify => identify::show_identify(ui, &mut s),
                    Step::Validate => identify::show_validate(ui, &mut s),
                    Step::Tune => tune::show(ui, &mut s),
                    Step::Verify => verify::show(ui, &mut s),
                    Step::Simulate => simulate::show(ui, &mut s),
                    Step::Report => report::show(ui, &mut s),
                }
            });
        }
        if let Some((target, current)) = browse {
            self.start_file_dialog(&target, &current);
        }
        shortcuts(ui.ctx(), &self.app, &mut self.view, &mut out);
        for a in out {
            self.app.apply(a);
        }
        if self.app.prompt.is_none() {
            self.view.prompt_text = None;
        }
        if self.app.busy() {
            // The jobs' waker repaints on each message; this is only a backstop.
            ui.ctx().request_repaint_after(4 * FRAME);
        }
    }

    /// Start a native file dialog on its own thread (it may block for minutes).
    fn start_file_dialog(&mut self, target: &PromptTarget, current: &str) {
        let (tx, rx) = channel();
        let target = target.clone();
        let current = PathBuf::from(current);
        std::thread::spawn(move || {
            let mut d = rfd::FileDialog::new();
            if let Some(dir) = current.parent().filter(|p| p.is_dir()) {
                d = d.set_directory(dir);
            }
            if let Some(name) = current.file_name() {
                d = d.set_file_name(name.to_string_lossy());
            }
            let picked = match target {
                PromptTarget::Open => d.add_filter("session", &["json"]).pick_file(),
                PromptTarget::ImportCsv => d.add_filter("dataset", &["csv"]).pick_file(),
                PromptTarget::ExportReport => d.pick_folder(),
                PromptTarget::SaveAs => d.add_filter("session", &["json"]).save_file(),
                PromptTarget::ExportC => d.add_filter("C source", &["c"]).save_file(),
                PromptTarget::Field(_) | PromptTarget::PlantCommand => None,
            };
            let _ = tx.send(picked);
        });
        self.view.file_dialog = Some(rx);
    }

    fn poll_file_dialog(&mut self, out: &mut Vec<Action>) {
        let Some(rx) = &self.view.file_dialog else {
            return;
        };
        match rx.try_recv() {
            Ok(Some(p)) => {
                self.view.file_dialog = None;
                let text = p.display().to_string();
                self.view.prompt_text = Some(text.clone());
                out.push(Action::PromptText(text));
            }
            Ok(None) | Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                self.view.file_dialog = None;
                self.app.say(
                    Level::Info,
                    "no file chosen (without a desktop file dialog, type the path)",
                );
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
        }
    }

    fn handle_close(&mut self, ctx: &egui::Context) {
        if self.app.should_quit {
            if !self.closing {
                self.closing = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            return;
        }
        if ctx.input(|i| i.viewport().close_requested()) && !self.closing {
            if self.app.dirty {
                // Unsaved changes: ask first, as `q` does in the terminal.
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.app.apply(Action::Quit);
            } else {
                self.closing = true;
            }
        }
    }

    fn handle_screenshot(&mut self, ctx: &egui::Context) {
        let Some(plan) = &mut self.screenshot else {
            return;
        };
        let started = *plan.started.get_or_insert_with(Instant::now);
        if let Some(rx) = &plan.result {
            if let Ok(r) = rx.try_recv() {
                match r {
                    Ok(()) => eprintln!("screenshot written to {}", plan.path.display()),
                    Err(e) => eprintln!("screenshot failed: {e}"),
                }
                self.screenshot = None;
                self.closing = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                return;
            }
        } else if started.elapsed() >= plan.delay {
            let (tx, rx) = channel();
            let path = plan.path.clone();
            let wake = ctx.clone();
            ctx.request_screenshot(move |img| {
                let _ = tx.send(write_png(&path, &img));
                wake.request_repaint();
            });
            plan.result = Some(rx);
        }
        ctx.request_repaint_after(Duration::from_millis(50));
    }
}

impl eframe::App for GuiApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.show(ui)));
        if let Err(panic) = res {
            if let Some(p) = self.app.write_recovery() {
                eprintln!(
                    "softpid crashed; your session was written to {}",
                    p.display()
                );
            }
            std::panic::resume_unwind(panic);
        }
        let ctx = ui.ctx().clone();
        self.handle_close(&ctx);
        self.handle_screenshot(&ctx);
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        // A clean exit: the crash-recovery file is no longer needed (as in the terminal UI).
        self.app.remove_autosave();
    }
}

/// The bundled fonts, with the monospace one (Hack) as a fallback of the proportional
/// family: it has the arrows and shapes the app's texts use (← → ▶ ■ ○), so nothing is
/// drawn as tofu and no system font is needed.
pub fn install_fonts(ctx: &egui::Context) {
    let mut fonts = egui::FontDefinitions::default();
    if let Some(fam) = fonts.families.get_mut(&egui::FontFamily::Proportional)
        && !fam.iter().any(|f| f == "Hack")
    {
        fam.push("Hack".to_owned());
    }
    ctx.set_fonts(fonts);
}

fn write_png(path: &std::path::Path, img: &egui::ColorImage) -> Result<(), String> {
    let [w, h] = img.size;
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(
        &mut bytes,
        u32::try_from(w).map_err(|e| e.to_string())?,
        u32::try_from(h).map_err(|e| e.to_string())?,
    );
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| e.to_string())?;
    writer
        .write_image_data(img.as_raw())
        .map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    crate::fsio::write_atomic(path, &bytes).map_err(|e| format!("{}: {}", path.display(), e.source))
}

fn top_bar(ui: &mut egui::Ui, app: &App, view: &mut ViewState, out: &mut Vec<Action>) {
    ui.horizontal(|ui| {
        ui.heading("softpid");
        ui.separator();
        let file = match &app.session_path {
            Some(p) => p.display().to_string(),
            None => "not saved yet".into(),
        };
        ui.label(format!(
            "session “{}” — {file}{}",
            app.session.name,
            if app.dirty { " (unsaved changes)" } else { "" }
        ));
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            if ui.button("Quit").clicked() {
                out.push(Action::Quit);
            }
            if ui.button("Help").clicked() {
                view.help = !view.help;
            }
            if ui
                .button("Save")
                .on_hover_text("save the session (Ctrl+S)")
                .clicked()
            {
                out.push(Action::Save);
            }
        });
    });
}

fn step_list(ui: &mut egui::Ui, app: &App, out: &mut Vec<Action>) {
    ui.add_space(6.0);
    ui.label(RichText::new("steps").strong());
    ui.add_space(4.0);
    for (i, s) in Step::ALL.into_iter().enumerate() {
        ui.horizontal(|ui| {
            let r = ui.selectable_label(app.step == s, format!("{} {}", i + 1, s.title()));
            if r.clicked() && app.step != s {
                out.push(Action::GoTo(s));
            }
            if app.done[i] {
                ui.label(RichText::new("√").color(Color32::from_rgb(80, 190, 90)));
            }
        });
    }
}

fn status_bar(ui: &mut egui::Ui, app: &App, out: &mut Vec<Action>) {
    ui.horizontal(|ui| {
        let color = match app.status.level {
            Level::Info => ui.visuals().text_color(),
            Level::Warn => widgets::color::WARN,
            Level::Error => Color32::from_rgb(230, 80, 70),
        };
        ui.label(RichText::new(&app.status.text).color(color));
    });
    for j in &app.jobs {
        ui.horizontal(|ui| {
            ui.add(
                egui::ProgressBar::new(j.progress.clamp(0.0, 1.0) as f32)
                    .desired_width(320.0)
                    .text(format!(
                        "{} {:.0}% {}",
                        j.kind.name(),
                        100.0 * j.progress,
                        j.label
                    )),
            );
            if ui.button("Cancel").clicked() {
                out.push(Action::Cancel);
            }
        });
    }
}

fn shortcuts(ctx: &egui::Context, app: &App, view: &mut ViewState, out: &mut Vec<Action>) {
    let (save, esc) = ctx.input_mut(|i| {
        (
            i.consume_key(egui::Modifiers::COMMAND, egui::Key::S),
            i.consume_key(egui::Modifiers::NONE, egui::Key::Escape),
        )
    });
    if save && app.prompt.is_none() && app.dialog.is_none() {
        out.push(Action::Save);
    }
    if esc && view.help && app.prompt.is_none() && app.dialog.is_none() {
        view.help = false;
    } else if esc && (app.prompt.is_some() || app.dialog.is_some() || app.busy()) {
        out.push(Action::Cancel);
    }
}

/// The open dialog or prompt as a bar above the step's panel (so it stays in the
/// window's accessibility tree), and the help window. Returns the prompt's target and
/// text when the user asked for the desktop file dialog.
fn modals(
    ui: &mut egui::Ui,
    app: &App,
    view: &mut ViewState,
    out: &mut Vec<Action>,
) -> Option<(PromptTarget, String)> {
    if let Some(d) = &app.dialog {
        let question = match d {
            Dialog::ConfirmQuit => "Quit with unsaved changes?".to_string(),
            Dialog::Recover(p) => format!(
                "softpid found an unsaved session in {}. Recover it?",
                p.display()
            ),
            Dialog::LongJob { kind, warning } => format!(
                "Before the {}: {warning}. Run the {} anyway?",
                kind.name(),
                kind.name()
            ),
        };
        egui::Panel::top("softpid-dialog").show(ui, |ui| {
            ui.label(question);
            ui.horizontal(|ui| {
                if ui.button("Yes").clicked() {
                    out.push(Action::Confirm(true));
                }
                if *d == Dialog::ConfirmQuit
                    && ui
                        .button("Save and quit")
                        .on_hover_text(
                            "save the session (asking for a path the first time), then quit",
                        )
                        .clicked()
                {
                    out.push(Action::SaveAndQuit);
                }
                if ui.button("No").clicked() {
                    out.push(Action::Confirm(false));
                }
            });
        });
        return None;
    }
    if let Some(p) = &app.prompt {
        let text = view.prompt_text.get_or_insert_with(|| p.buffer.clone());
        let mut browse = false;
        egui::Panel::top("softpid-prompt").show(ui, |ui| {
            ui.label(&p.title);
            let r = ui.name_inputs("prompt text", |ui| {
                ui.add(egui::TextEdit::singleline(text).desired_width(420.0))
            });
            let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if p.target == PromptTarget::Open && !app.session_files.is_empty() {
                ui.label("sessions found (click one, or ↑ ↓ outside the text box):");
                for (i, f) in app.session_files.iter().enumerate() {
                    let name = f.display().to_string();
                    if ui.selectable_label(*text == name, &name).clicked() {
                        *text = name;
                        out.push(Action::Select(i));
                    }
                }
                // ↑ / ↓ while the text box does not have the focus walk the list.
                if !r.has_focus() {
                    let (up, down) = ui.input_mut(|i| {
                        (
                            i.consume_key(egui::Modifiers::NONE, egui::Key::ArrowUp),
                            i.consume_key(egui::Modifiers::NONE, egui::Key::ArrowDown),
                        )
                    });
                    let n = app.session_files.len();
                    let cur = app
                        .session_files
                        .iter()
                        .position(|f| f.display().to_string() == *text);
                    let next = match (up, down) {
                        (true, false) => Some(cur.map_or(n - 1, |i| (i + n - 1) % n)),
                        (false, true) => Some(cur.map_or(0, |i| (i + 1) % n)),
                        _ => None,
                    };
                    if let Some(i) = next {
                        *text = app.session_files[i].display().to_string();
                        out.push(Action::Select(i));
                    }
                }
            }
            ui.horizontal(|ui| {
                if ui.button("OK").clicked() || enter {
                    out.push(Action::PromptText(text.clone()));
                    out.push(Action::Activate);
                }
                if ui.button("Cancel").clicked() {
                    out.push(Action::Cancel);
                }
                if !matches!(
                    p.target,
                    PromptTarget::Field(_) | PromptTarget::PlantCommand
                ) && ui
                    .add_enabled(view.file_dialog.is_none(), egui::Button::new("Browse…"))
                    .on_hover_text("choose with the desktop file dialog, where there is one")
                    .clicked()
                {
                    browse = true;
                }
            });
        });
        return browse.then(|| (p.target.clone(), text.clone()));
    }
    if view.help {
        let mut open = true;
        let mut close = false;
        egui::Window::new("Help")
            .open(&mut open)
            .collapsible(false)
            .show(ui.ctx(), |ui| {
                for (k, v) in HELP {
                    ui.horizontal(|ui| {
                        ui.label(RichText::new(*k).strong());
                        ui.label(*v);
                    });
                }
                if ui.button("Close").clicked() {
                    close = true;
                }
            });
        view.help = open && !close;
    }
    None
}

/// The window's controls, for the help window and the README.
pub const HELP: &[(&str, &str)] = &[
    (
        "steps",
        "click a step on the left; √ marks the completed ones",
    ),
    (
        "number fields",
        "type a value and press Enter (or leave the field); − / + step it",
    ),
    ("choices", "click the value to cycle it, ◀ to go back"),
    (
        "buttons",
        "run the experiment, the identification, the optimiser, …",
    ),
    ("order table", "click a row to use that order's model"),
    (
        "root locus",
        "drag a closed-loop pole (■) along its branch to set the gain",
    ),
    (
        "gain sliders",
        "drag kp, ki, kd; the field beside shows the exact value",
    ),
    (
        "Verify",
        "Run verification on the finger; click a candidate row (or Adopt recommended) to make it the session's controller",
    ),
    (
        "Simulate",
        "Run ▶ / Pause, Restart, speed, baseline overlay",
    ),
    (
        "Report",
        "save, save as, open, export the report and the C controller",
    ),
    ("Ctrl+S", "save the session"),
    (
        "quitting",
        "with unsaved changes: Yes quits, Save and quit saves first (a failed save does not quit), No stays",
    ),
    ("Esc", "close a prompt or dialog; cancel the running job"),
];
