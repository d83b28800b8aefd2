//! End to end: the real `softpid` binary in a tmux pane, at 80×24 and at 120×40. Each walk
//! starts it, walks the eight steps with `send-keys` (running the experiment and the
//! identification, applying Ziegler–Nichols and changing a gain, running the plant
//! verification and adopting the recommended candidate, running the live simulation), saves,
//! exports the report, quits; asserts on `capture-pane` text at each step, on the saved session
//! file and the exported C controller, and that the terminal is back to normal after quitting
//! (alternate screen off, the shell's output visible). A third test fits eight orders at 80×24
//! and walks the selection to the last row of the order table: it stays on screen, with its
//! "k of n", and Enter chooses it.
//!
//! The panic-injection tests prove the crash path with a real panic (the debug binary's
//! `SOFTPID_TEST_PANIC`, then F12: see `softpid::tui::inject`), once in the event loop and once
//! inside a frame's drawing: after an edit, the panic leaves the terminal restored (alternate
//! screen off, mouse reporting off, cursor shown, `stty -a` in the pane shows `icanon echo`,
//! the panic message on the normal screen), the session in a recovery file that loads as a
//! session with the edit in it, and the next start offers it; accepting brings the edit back.
//!
//! Needs tmux (`.ci/run` installs it): without it the tests fail under `CI` and say why;
//! elsewhere they print why and pass.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

struct Tmux {
    socket: String,
}

impl Tmux {
    /// The binary started in a fresh tmux server (its own socket) in a `w`×`h` pane, in the
    /// folder `dir`; None (after saying why) when tmux is missing outside CI.
    fn start(dir: &Path, w: u16, h: u16) -> Option<Tmux> {
        Self::start_with(dir, w, h, "", "", "")
    }

    /// As [`Tmux::start`], the binary run with `env` (`VAR=value …`, prepended to the
    /// command), and `after` run by the pane's shell once it exits (before the final sleep);
    /// `tag` tells apart two servers of one test.
    fn start_with(dir: &Path, w: u16, h: u16, tag: &str, env: &str, after: &str) -> Option<Tmux> {
        if !common::tool_present_or_skip(
            Command::new("tmux").arg("-V").output().is_ok(),
            "tmux",
            "the end-to-end terminal test did not run (apt-get install tmux)",
        ) {
            return None;
        }
        let bin = env!("CARGO_BIN_EXE_softpid");
        let t = Tmux {
            socket: format!("softpid-e2e-{}-{w}x{h}{tag}", std::process::id()),
        };
        let cmd = format!(
            "cd {} && {env} {bin}; echo SOFTPID-EXITED:$?; {after} sleep 60",
            dir.display()
        );
        let (ws, hs) = (w.to_string(), h.to_string());
        t.run(&[
            "new-session",
            "-d",
            "-s",
            "e2e",
            "-x",
            &ws,
            "-y",
            &hs,
            "-e",
            "TERM=xterm-256color",
            &cmd,
        ]);
        Some(t)
    }

    fn run(&self, args: &[&str]) -> String {
        let out = Command::new("tmux")
            .arg("-L")
            .arg(&self.socket)
            .args(args)
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn keys(&self, keys: &[&str]) {
        for k in keys {
            self.run(&["send-keys", "-t", "e2e", k]);
            std::thread::sleep(Duration::from_millis(60));
        }
    }

    fn screen(&self) -> String {
        self.run(&["capture-pane", "-p", "-t", "e2e"])
    }

    /// The pane's normal screen with its scrollback.
    fn history(&self) -> String {
        self.run(&["capture-pane", "-p", "-S", "-", "-t", "e2e"])
    }

    /// A tmux format of the pane, e.g. `#{alternate_on}`.
    fn format(&self, f: &str) -> String {
        self.run(&["display-message", "-p", "-t", "e2e", f])
            .trim()
            .to_string()
    }

    /// Wait until the pane shows `text`; panics with the screen after `secs`.
    fn wait_for(&self, text: &str, secs: u64) -> String {
        let end = Instant::now() + Duration::from_secs(secs);
        loop {
            let s = self.screen();
            if has(&s, text) {
                return s;
            }
            if Instant::now() > end {
                panic!("timed out waiting for {text:?}; screen:\n{s}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["-L", &self.socket, "kill-server"])
            .output();
    }
}

/// From the start screen: the finger's [Use this finger], the experiment run, then Identify with
/// orders up to `max_order` on one trial; the screen once the order table is in.
fn experiment_and_identify(t: &Tmux, max_order: &str) -> String {
    // definition, 8 parameters, drawn at u, plant: the button is the 11th row.
    t.keys(&repeat("Down", 10));
    t.keys(&["Enter"]);
    let s = t.wait_for("▶2 Experiment", 10);
    assert!(has(&s, "design preview"), "{s}");
    t.keys(&repeat("Down", 8));
    t.keys(&["Enter"]);
    let s = t.wait_for("experiment done", 120);
    assert!(has(&s, "warm-up 250 shaded"), "{s}");
    t.keys(&["Tab"]);
    t.wait_for("▶3 Identify", 10);
    t.keys(&["Down", "Down", "Enter", "BSpace", max_order, "Enter"]);
    t.keys(&["Down", "Down", "Enter", "BSpace", "1", "Enter"]);
    t.keys(&["Down", "Down", "Down", "Enter"]);
    t.wait_for("recommended n =", 300)
}

/// The screen with rows joined where the status line or a box wrapped them: every run of
/// whitespace (line breaks included) becomes one space, borders dropped.
fn flat(screen: &str) -> String {
    screen
        .replace(['│', '┌', '┐', '└', '┘', '─'], " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// `text` is on `screen`, as drawn or wrapped across rows.
fn has(screen: &str, text: &str) -> bool {
    screen.contains(text) || flat(screen).contains(&flat(text))
}

fn repeat(k: &'static str, n: usize) -> Vec<&'static str> {
    vec![k; n]
}

#[test]
fn walks_all_eight_steps_at_80x24_saves_and_restores_the_terminal() {
    walk(80, 24);
}

#[test]
fn walks_all_eight_steps_at_120x40_saves_and_restores_the_terminal() {
    walk(120, 40);
}

/// The whole walk in a `w`×`h` pane. Checks read the screen as a person would; texts that
/// wrap on a narrow screen are read from [`flat`].
fn walk(w: u16, h: u16) {
    let tmp = tempfile::tempdir().unwrap();
    let Some(t) = Tmux::start(tmp.path(), w, h) else {
        return;
    };

    // 1 Finger.
    let s = t.wait_for("▶1 Finger", 20);
    assert!(has(&s, "chain at rest"), "{s}");
    assert!(has(&s, "▶1 Finger"), "{s}");
    // The help overlay (the terminal UI's own view state) takes the keys until Esc.
    t.keys(&["?"]);
    t.wait_for("keys — Finger (Esc closes)", 10);
    t.keys(&["Tab"]);
    let s = t.wait_for("keys — Finger", 10);
    assert!(has(&s, "▶1 Finger"), "Tab went past the overlay: {s}");
    t.keys(&["Escape"]);
    let end = Instant::now() + Duration::from_secs(10);
    while t.screen().contains("keys — Finger") {
        assert!(Instant::now() < end, "Esc did not close the help overlay");
        std::thread::sleep(Duration::from_millis(50));
    }
    // 2 Experiment: run it; 3 Identify: orders up to 3, one trial.
    let s = experiment_and_identify(&t, "3");
    assert!(has(&s, "order table"), "{s}");
    assert!(has(&s, "★"), "{s}");

    // 4 Validate: accept the model.
    t.keys(&["Tab"]);
    let s = t.wait_for("▶4 Validate", 10);
    assert!(has(&s, "fresh data"), "{s}");
    assert!(has(&s, "residual ACF"), "{s}");
    t.keys(&["Enter"]);

    // 5 Tune: it opens on the rule's design (Ziegler–Nichols), not on zero gains.
    let s = t.wait_for("▶5 Tune", 10);
    assert!(has(&s, "root locus"), "{s}");
    assert!(has(&s, "closed loop stable"), "{s}");
    for gain in ["kp", "ki", "kd"] {
        let line = s
            .lines()
            .find(|l| l.contains(&format!("│{gain} ")))
            .unwrap_or_else(|| panic!("no {gain} field on Tune:\n{s}"));
        let value: f64 = line
            .split('│')
            .nth(3)
            .and_then(|f| f.split_whitespace().last())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no number in `{line}`"));
        assert!(
            value > 0.0,
            "{gain} is {value} right after identification:\n{s}"
        );
    }
    // Re-apply the rule (field 13, from the first), then kp (field 1) up by a coarse step.
    t.keys(&repeat("Down", 13));
    t.keys(&["Enter"]);
    let s = t.wait_for("zn: kp", 10);
    assert!(has(&s, "closed loop stable"), "{s}");
    t.keys(&repeat("Up", 12));
    t.keys(&["L"]);
    let s = t.wait_for("manual: kp", 10);
    assert!(has(&s, "loop type"), "{s}");

    // 6 Verify: every candidate and the Tune controller on the finger; the recommended row
    // is selected when the table arrives, and Enter on it adopts it.
    t.keys(&["Tab"]);
    let s = t.wait_for("▶6 Verify", 10);
    assert!(has(&s, "[ Run verification on the finger ]"), "{s}");
    t.keys(&["Enter"]);
    let s = t.wait_for("verified ", 600);
    assert!(has(&s, "candidates ("), "the table: {s}");
    assert!(has(&s, "★"), "a recommended row: {s}");
    assert!(
        has(&s, "Enter adopts the selected row"),
        "nothing adopted yet: {s}"
    );
    t.keys(&["Enter"]);
    // Wait for the adoption itself: "adopted " flattened also matches the table's title
    // ("✔ adopted; RMSE*"), which is on screen before the key is handled.
    let s = t.wait_for("★✔", 10);
    assert!(
        s.contains("★✔"),
        "the recommended row is the adopted one: {s}"
    );
    if w >= 100 {
        assert!(has(&s, "(recommended), verified"), "{s}");
    }

    // 7 Simulate: live at 1×, pause, then max speed to the end, baseline on.
    t.keys(&["Tab"]);
    t.wait_for("▶7 Simulate", 10);
    t.keys(&["Down", "Enter"]);
    t.wait_for("[ Pause ]", 10);
    t.keys(&["Space"]);
    t.wait_for("[ Resume ]", 10);
    let s = t.wait_for("paused", 10);
    assert!(has(&s, "ramp tracking on the finger"), "{s}");
    t.keys(&["x", "x", "Space", "b"]);
    let s = t.wait_for("simulation finished", 180);
    assert!(has(&s, "baseline"), "{s}");
    assert!(
        has(&s, "ramp RMSE* "),
        "the verdict in the status line: {s}"
    );

    // 8 Report: save (the prompt offers sessions/NAME.json), then export the report into
    // the folder the prompt offers (report/).
    t.keys(&["Tab"]);
    let s = t.wait_for("▶8 Report", 10);
    assert!(has(&s, "not saved yet"), "{s}");
    t.keys(&["s"]);
    t.wait_for("save session as", 10);
    t.keys(&["Enter"]);
    let s = t.wait_for("session saved to", 20);
    assert!(has(&s, "sessions/thesis.json"), "{s}");
    t.keys(&repeat("Down", 3));
    t.keys(&["Enter"]);
    t.wait_for("export the report into folder", 10);
    t.keys(&["Enter"]);
    let s = t.wait_for("written ", 60);
    assert!(has(&s, "report.html"), "{s}");

    // Quit: nothing unsaved, so no question; the shell gets the terminal back.
    t.keys(&["q"]);
    let s = t.wait_for("SOFTPID-EXITED:0", 10);
    assert!(!has(&s, "▶"), "the UI is gone after quitting:\n{s}");
    assert_eq!(
        t.run(&["display-message", "-p", "-t", "e2e", "#{alternate_on}"])
            .trim(),
        "0"
    );

    // The saved session holds every step's results.
    let file = tmp.path().join("sessions/thesis.json");
    let (sess, _) = softpid::session::Session::load(&file).unwrap();
    assert_eq!(sess.experiment.dataset.as_ref().unwrap().len(), 1050);
    assert_eq!(sess.identification.settings.max_order, 3);
    assert_eq!(
        sess.identification.order_table.as_ref().unwrap().rows.len(),
        3
    );
    assert!(sess.identification.model.is_some());
    // The verification's table and the adoption: the controller is the recommended row's.
    let v = sess.verification.result.as_ref().unwrap();
    let a = sess.verification.adopted.as_ref().unwrap();
    assert_eq!(a.kind, softpid::session::AdoptionKind::Recommended);
    assert_eq!(a.candidate, v.recommended);
    assert!(a.verified);
    let cand = &v.candidates[a.candidate.unwrap()];
    // The last row is the Tune controller as it was: ZN with kp up by the coarse step.
    let user = v.candidates.last().unwrap();
    assert_eq!(
        user.candidate.name,
        softpid::sim::candidates::USER_CANDIDATE
    );
    let r = sess.controller.result.clone().unwrap();
    // ZN on the thesis loop (P-only with the extra integrator) of the session's model: the
    // adopted controller's own ultimate point is of its own structure.
    let zn = softpid::sim::candidates::zn_pid_extra(
        sess.identification.model.as_ref().unwrap(),
        "model",
    )
    .unwrap();
    assert!(
        (user.candidate.config.kp - 1.1 * zn.kp).abs() < 1e-9 * zn.kp,
        "the Tune row has kp changed by the coarse step"
    );
    assert_eq!(r.pid, cand.candidate.config, "the adopted controller");
    // Stable on its design model (which may be a neighbour of the session's model).
    assert_eq!(cand.model_loop_stable, Some(true));
    // The exported C controller carries the adopted gains, exactly.
    let c = std::fs::read_to_string(tmp.path().join("report/softpid_controller.c")).unwrap();
    let kp: f64 = c
        .lines()
        .find_map(|l| l.strip_prefix("#define SOFTPID_KP "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no SOFTPID_KP in\n{c}"));
    assert_eq!(kp, cand.candidate.config.kp);
    assert_eq!(kp, r.pid.kp);
    assert!(
        !Path::new(&tmp.path().join("sessions/.autosave.json")).exists(),
        "clean quit removes the autosave"
    );
}

#[test]
fn at_80x24_the_selected_last_row_of_an_eight_order_table_stays_on_screen_and_enter_chooses_it() {
    let tmp = tempfile::tempdir().unwrap();
    let Some(t) = Tmux::start(tmp.path(), 80, 24) else {
        return;
    };
    t.wait_for("▶1 Finger", 20);
    // Identify: orders 1 to 8, one trial.
    let s = experiment_and_identify(&t, "8");
    assert!(
        has(&s, "of 8 orders"),
        "the table says where the selection is: {s}"
    );
    // Past the fields (8) to the last of the eight rows, and beyond: it stops there.
    t.keys(&repeat("Down", 20));
    let s = t.wait_for("8 of 8 orders", 10);
    let row = s
        .lines()
        .find(|l| l.contains("8/8/8/1"))
        .unwrap_or_else(|| panic!("the selected row (order 8) is not on screen:\n{s}"));
    assert!(
        row.split('│').nth(3).is_some_and(|c| c
            .trim_start()
            .trim_start_matches(['★', '✔'])
            .trim_start()
            .starts_with('8')),
        "the row of order 8 is drawn in the table: `{row}`"
    );
    // Enter chooses it: marked ✔ and said on the status line.
    t.keys(&["Enter"]);
    let s = t.wait_for("model of order 8 chosen", 20);
    let row = s.lines().find(|l| l.contains("8/8/8/1")).unwrap();
    assert!(row.contains("✔8"), "the chosen row is marked: `{row}`");
    t.keys(&["q"]);
    let s = t.wait_for("quit", 10);
    assert!(
        has(&s, "save and quit"),
        "the quit question offers saving: {s}"
    );
    t.keys(&["y"]);
    t.wait_for("SOFTPID-EXITED:0", 10);
}

#[test]
fn a_panic_in_the_event_loop_restores_the_terminal_writes_the_recovery_file_and_the_next_start_offers_it()
 {
    panic_and_recover("event", "a");
}

#[test]
fn a_panic_while_drawing_restores_the_terminal_writes_the_recovery_file_and_the_next_start_offers_it()
 {
    panic_and_recover("draw", "b");
}

/// Edit the experiment's seed to 4242, panic `at` (`event` or `draw`), check the terminal,
/// the recovery file and the next start's offer (`tag` keeps the two tests' servers apart).
fn panic_and_recover(at: &str, tag: &str) {
    let tmp = tempfile::tempdir().unwrap();
    // No backtrace: the panic message and what follows it stay on one screen.
    let env = format!("RUST_BACKTRACE=0 SOFTPID_TEST_PANIC={at}");
    let Some(t) = Tmux::start_with(tmp.path(), 80, 24, tag, &env, "stty -a;") else {
        return;
    };
    t.wait_for("▶1 Finger", 20);
    // The experiment's seed (field 8 of step 2) typed as 4242: the session is dirty.
    t.keys(&["2"]);
    t.wait_for("▶2 Experiment", 10);
    t.keys(&repeat("Down", 7));
    t.keys(&["Enter", "BSpace", "4242", "Enter"]);
    let s = t.wait_for("4242", 10);
    assert!(
        has(&s, "[modified]"),
        "the edit made the session dirty: {s}"
    );
    assert_eq!(
        t.format("#{mouse_any_flag}"),
        "1",
        "the UI reports the mouse"
    );

    // The panic: the process dies with Rust's panic exit code, after leaving the UI.
    t.keys(&["F12"]);
    t.wait_for("SOFTPID-EXITED:101", 20);
    // The normal screen as the shell left it (`stty -a` below may scroll it).
    let s = t.history();
    assert!(!has(&s, "▶"), "the UI is gone after the panic:\n{s}");
    assert!(
        has(&s, &format!("SOFTPID_TEST_PANIC={at}: the injected panic")),
        "the panic message is printed on the normal screen:\n{s}"
    );
    let crashed = "softpid crashed; your session was written to sessions/.autosave.json";
    let (msg, note) = (s.find("the injected panic"), s.find(crashed));
    assert!(
        msg.is_some() && note.is_some() && msg < note,
        "the panic message, then where the session went, neither drawn over:\n{s}"
    );
    assert_eq!(t.format("#{alternate_on}"), "0", "alternate screen left");
    assert_eq!(t.format("#{mouse_any_flag}"), "0", "mouse reporting off");
    assert_eq!(t.format("#{cursor_flag}"), "1", "cursor shown");
    // `stty -a`, run by the pane's shell after the crash: the line discipline is cooked again.
    let s = t.wait_for("icanon", 10);
    let flags: Vec<&str> = s.split_whitespace().collect();
    for f in ["icanon", "echo", "isig"] {
        assert!(flags.contains(&f), "raw mode is off (`{f}` set):\n{s}");
    }
    drop(t);

    // The recovery file is a valid session with the edit.
    let file = tmp.path().join("sessions/.autosave.json");
    let (sess, warnings) = softpid::session::Session::load(&file).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(sess.experiment.design.seed(), Some(4242));

    // The next start (no injection) offers it; yes brings the seed back.
    let t = Tmux::start_with(tmp.path(), 80, 24, &format!("{tag}2"), "", "").unwrap();
    let s = t.wait_for("Recover the session from", 20);
    assert!(has(&s, "sessions/.autosave.json? (y/n)"), "{s}");
    t.keys(&["y"]);
    t.wait_for("recovered the session from sessions/.autosave.json", 10);
    t.keys(&["2"]);
    t.wait_for("▶2 Experiment", 10);
    // The field list scrolls to the selected seed.
    t.keys(&repeat("Down", 7));
    let s = t.wait_for("seed", 10);
    let seed = s
        .lines()
        .find(|l| l.contains("seed"))
        .unwrap_or_else(|| panic!("no seed field:\n{s}"));
    assert!(seed.contains("4242"), "the recovered seed: `{seed}`");
    // Recovered but not saved: quitting asks.
    t.keys(&["q"]);
    t.wait_for("Quit anyway?", 10);
    t.keys(&["y"]);
    t.wait_for("SOFTPID-EXITED:0", 10);
}
