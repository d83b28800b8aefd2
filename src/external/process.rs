//! [`ProcessPlant`]: a plant process spoken to over the plant protocol (docs/architecture.md
//! §3.11), as a [`Plant`].
//!
//! Life cycle: [`ProcessPlant::spawn`] starts the command, reads the hello (bounded by
//! [`ExternalOptions::start_timeout`]) and checks it; [`ProcessPlant::reset`] brings the plant to
//! rest (or to its initial state) and reads the first measurement; then each
//! [`Plant::advance`] is one round trip: the input, clamped to the declared range and rate, goes
//! out as a `step`, and the reply (bounded by [`ExternalOptions::step_timeout`]) is kept for the
//! next [`Plant::measure`]. [`ProcessPlant::close`] (also on drop) sends the safe input, closes
//! the pipe, waits up to [`CLOSE_WAIT`] for the process and kills it after that.
//!
//! Threads: one reads the plant's stdout line by line into a channel (so every wait is a
//! `recv_timeout`), one reads its stderr into a log ([`ProcessPlant::stderr_lines`]), echoed to
//! our stderr when [`ExternalOptions::echo_stderr`] is set. Lines longer than [`MAX_LINE`] bytes
//! are a protocol error (a plant writing binary junk cannot exhaust memory).
//!
//! Trait: [`Plant::advance`] was already fallible; a failure here is
//! [`PlantError::External`] with the whole sentence (plant, sample, what), and the plant is
//! closed with the safe input at once. [`Plant::measure`] stays infallible: it returns the
//! measurement the last round trip brought.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::protocol::{Hello, HostMsg, PlantMsg, decode_plant, encode};
use crate::plant::{Plant, PlantError};

/// Longest line accepted from a plant, bytes.
pub const MAX_LINE: usize = 1 << 20;
/// How long [`ProcessPlant::close`] waits for the process to exit before killing it.
pub const CLOSE_WAIT: Duration = Duration::from_secs(2);
/// Lines of the plant's stderr kept in the log.
pub const STDERR_KEPT: usize = 200;

/// The `exec:` plant command: the program and its arguments, split like a shell line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlantCommand {
    /// The command as the user wrote it (after `exec:`).
    pub line: String,
    /// Program.
    pub program: String,
    /// Arguments.
    pub args: Vec<String>,
}

impl PlantCommand {
    /// Parse `exec:CMD ARGS` (or the bare command line); quotes and backslashes as in a POSIX
    /// shell, no expansion.
    pub fn parse(spec: &str) -> Result<Self, String> {
        let line = spec.strip_prefix("exec:").unwrap_or(spec).trim();
        let words = shlex::split(line)
            .ok_or_else(|| format!("`{line}` has an unclosed quote or a trailing backslash"))?;
        let mut it = words.into_iter();
        let program = it.next().ok_or("the plant command is empty")?;
        Ok(Self {
            line: line.to_string(),
            program,
            args: it.collect(),
        })
    }
}

/// Waits and logging of a [`ProcessPlant`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalOptions {
    /// Longest wait for the hello and for each reset, s.
    pub start_timeout: Duration,
    /// Longest wait for the reply to each step, s.
    pub step_timeout: Duration,
    /// Echo the plant's stderr to ours, prefixed by its name (CLI: yes; TUI: no).
    pub echo_stderr: bool,
}

impl Default for ExternalOptions {
    fn default() -> Self {
        Self {
            start_timeout: Duration::from_secs(60),
            step_timeout: Duration::from_secs(5),
            echo_stderr: false,
        }
    }
}

/// Everything that can go wrong with a plant process, each naming the plant (and the sample).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExternalError {
    /// The command could not be started.
    #[error("plant `{command}`: cannot start it: {reason}")]
    Spawn {
        /// The command line.
        command: String,
        /// Why.
        reason: String,
    },
    /// The hello was missing, late or invalid.
    #[error("plant `{command}`: {reason}")]
    Hello {
        /// The command line.
        command: String,
        /// Why.
        reason: String,
    },
    /// The plant runs at another sample time than the run needs.
    #[error(
        "plant `{name}` runs at ts = {plant} s but this run needs ts = {needed} s: set the plant's sample time or the run's"
    )]
    SampleTime {
        /// The plant's name.
        name: String,
        /// Its declared ts.
        plant: f64,
        /// The run's ts.
        needed: f64,
    },
    /// The closed loop could not start (e.g. the controller's sample time).
    #[error("the closed loop on plant `{name}` cannot start: {reason}")]
    Loop {
        /// The plant's name.
        name: String,
        /// Why.
        reason: String,
    },
    /// A reply was late, malformed, out of order, or the process is gone.
    #[error("plant `{name}` at sample {k}: {reason}")]
    Sample {
        /// The plant's name.
        name: String,
        /// The sample the reply was for.
        k: usize,
        /// What went wrong (ends with the plant's last stderr line when there is one).
        reason: String,
    },
}

enum Line {
    Text(String),
    Eof,
    Failed(String),
}

/// A plant process (see the module header).
pub struct ProcessPlant {
    command: PlantCommand,
    hello: Hello,
    opts: ExternalOptions,
    child: Option<Child>,
    stdin: Option<ChildStdin>,
    lines: Receiver<Line>,
    stderr: Arc<Mutex<VecDeque<String>>>,
    /// Index of the current measurement.
    k: usize,
    t: f64,
    y: f64,
    channels: Vec<f64>,
    last_u: Option<f64>,
    safe: f64,
    clamped: usize,
    failed: bool,
    round_trips: usize,
    /// A tip force to send with the next step.
    pending_tip_force: Option<[f64; 2]>,
}

impl std::fmt::Debug for ProcessPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ProcessPlant")
            .field("command", &self.command.line)
            .field("name", &self.hello.name)
            .field("k", &self.k)
            .finish_non_exhaustive()
    }
}

fn read_lines<R: Read>(r: R, tx: std::sync::mpsc::Sender<Line>) {
    let mut r = BufReader::new(r);
    loop {
        let mut buf = Vec::new();
        match (&mut r)
            .take(MAX_LINE as u64 + 1)
            .read_until(b'\n', &mut buf)
        {
            Ok(0) => {
                let _ = tx.send(Line::Eof);
                return;
            }
            Ok(n) if n > MAX_LINE => {
                let _ = tx.send(Line::Failed(format!("a line longer than {MAX_LINE} bytes")));
                return;
            }
            Ok(_) => {
                let text = match String::from_utf8(buf) {
                    Ok(s) => Line::Text(s),
                    Err(_) => Line::Failed("a line that is not UTF-8".to_string()),
                };
                if tx.send(text).is_err() {
                    return;
                }
            }
            Err(e) => {
                let _ = tx.send(Line::Failed(format!("reading its output failed: {e}")));
                return;
            }
        }
    }
}

impl ProcessPlant {
    /// Start `command`, read and check its hello. `safe_default` is the safe input when the
    /// plant declares none (the run's operating input u₀; clamped to the range).
    pub fn spawn(
        command: &PlantCommand,
        opts: &ExternalOptions,
        safe_default: f64,
    ) -> Result<Self, ExternalError> {
        let mut child = Command::new(&command.program)
            .args(&command.args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| ExternalError::Spawn {
                command: command.line.clone(),
                reason: e.to_string(),
            })?;
        let stdout = child.stdout.take().ok_or_else(|| ExternalError::Spawn {
            command: command.line.clone(),
            reason: "no stdout pipe".to_string(),
        })?;
        let (tx, lines) = channel();
        std::thread::spawn(move || read_lines(stdout, tx));
        let stderr = Arc::new(Mutex::new(VecDeque::new()));
        if let Some(err) = child.stderr.take() {
            let log = Arc::clone(&stderr);
            let echo = opts.echo_stderr;
            let label = command.program.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(err).lines() {
                    let Ok(line) = line else { return };
                    if echo {
                        eprintln!("plant {label}: {line}");
                    }
                    if let Ok(mut q) = log.lock() {
                        if q.len() == STDERR_KEPT {
                            q.pop_front();
                        }
                        q.push_back(line);
                    }
                }
            });
        }
        let stdin = child.stdin.take();
        let mut plant = Self {
            command: command.clone(),
            hello: Hello {
                protocol: super::protocol::PROTOCOL_VERSION,
                name: command.line.clone(),
                ts: f64::NAN,
                input: super::protocol::InputSpec {
                    min: f64::NEG_INFINITY,
                    max: f64::INFINITY,
                    rate: None,
                    safe: None,
                    unit: None,
                },
                output: Default::default(),
                channels: vec![],
                reproducible: false,
                tip_force: false,
            },
            opts: opts.clone(),
            child: Some(child),
            stdin,
            lines,
            stderr,
            k: 0,
            t: 0.0,
            y: f64::NAN,
            channels: vec![],
            last_u: None,
            safe: safe_default,
            clamped: 0,
            failed: false,
            round_trips: 0,
            pending_tip_force: None,
        };
        let hello_err = |reason: String| ExternalError::Hello {
            command: command.line.clone(),
            reason,
        };
        let msg = plant
            .receive(opts.start_timeout)
            .map_err(|r| hello_err(format!("no hello: {r}")))?;
        let hello = match msg {
            PlantMsg::Hello(h) => h,
            PlantMsg::Error { message } => {
                return Err(hello_err(format!("the plant says: {message}")));
            }
            other => {
                return Err(hello_err(format!(
                    "expected a hello first, got {}",
                    encode(&other)
                )));
            }
        };
        hello
            .validate()
            .map_err(|r| hello_err(format!("its hello is invalid: {r}")))?;
        plant.safe = hello
            .input
            .safe
            .unwrap_or(safe_default)
            .clamp(hello.input.min, hello.input.max);
        plant.hello = hello;
        Ok(plant)
    }

    /// [`ProcessPlant::spawn`] for a run at sample time `ts`: refused when the plant runs at
    /// another one (the one start of the CLI and the app's jobs).
    pub fn start_for(
        command: &PlantCommand,
        opts: &ExternalOptions,
        ts: f64,
        safe_default: f64,
    ) -> Result<Self, ExternalError> {
        let p = Self::spawn(command, opts, safe_default)?;
        p.check_ts(ts)?;
        Ok(p)
    }

    /// The plant's hello.
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// The command it was started with.
    pub fn command(&self) -> &PlantCommand {
        &self.command
    }

    /// The plant's name from its hello.
    pub fn name(&self) -> &str {
        &self.hello.name
    }

    /// Refuse a run at another sample time than the plant's (relative 1e-9).
    pub fn check_ts(&self, ts: f64) -> Result<(), ExternalError> {
        if (self.hello.ts - ts).abs() > 1e-9 * ts.abs() {
            return Err(ExternalError::SampleTime {
                name: self.hello.name.clone(),
                plant: self.hello.ts,
                needed: ts,
            });
        }
        Ok(())
    }

    /// How many inputs were clamped to the declared range or rate so far.
    pub fn clamped(&self) -> usize {
        self.clamped
    }

    /// Round trips (steps) since the start.
    pub fn round_trips(&self) -> usize {
        self.round_trips
    }

    /// The last lines of the plant's stderr (at most [`STDERR_KEPT`]).
    pub fn stderr_lines(&self) -> Vec<String> {
        self.stderr
            .lock()
            .map(|q| q.iter().cloned().collect())
            .unwrap_or_default()
    }

    /// The input actually sent for `u`: clamped to the declared range, then to the rate limit
    /// from the last input sent.
    pub fn clamp_input(&self, u: f64) -> f64 {
        let i = &self.hello.input;
        let mut v = u.clamp(i.min, i.max);
        if let (Some(rate), Some(last)) = (i.rate, self.last_u) {
            let d = rate * self.hello.ts;
            v = v.clamp(last - d, last + d);
        }
        v
    }

    /// Bring the plant to rest at `rest` (`None`: its initial state); time restarts at 0 and
    /// the first measurement is read.
    pub fn reset(&mut self, rest: Option<f64>) -> Result<(), ExternalError> {
        self.pending_tip_force = None;
        let rest = rest.map(|u| u.clamp(self.hello.input.min, self.hello.input.max));
        self.last_u = rest;
        self.k = 0;
        let timeout = self.opts.start_timeout;
        self.exchange(HostMsg::Reset { rest }, 0, timeout)
    }

    /// Send `msg` and read the sample `expect_k` within `timeout`; on failure close the plant
    /// with the safe input and return the error.
    fn exchange(
        &mut self,
        msg: HostMsg,
        expect_k: usize,
        timeout: Duration,
    ) -> Result<(), ExternalError> {
        let result = self.exchange_inner(msg, expect_k, timeout);
        if let Err(reason) = result {
            self.failed = true;
            self.close();
            let last = self.stderr_lines().pop();
            let reason = match last {
                Some(l) if !l.trim().is_empty() => {
                    format!("{reason} (its last stderr line: `{}`)", l.trim())
                }
                _ => reason,
            };
            return Err(ExternalError::Sample {
                name: self.hello.name.clone(),
                k: expect_k,
                reason,
            });
        }
        Ok(())
    }

    fn exchange_inner(
        &mut self,
        msg: HostMsg,
        expect_k: usize,
        timeout: Duration,
    ) -> Result<(), String> {
        if self.failed || self.stdin.is_none() {
            return Err("the plant was closed after an earlier failure".to_string());
        }
        self.send(&msg)?;
        match self.receive(timeout)? {
            PlantMsg::Sample { k, t, y, channels } => {
                if k != expect_k {
                    return Err(format!("the reply is for sample {k}, expected {expect_k}"));
                }
                if !(t.is_finite() && y.is_finite()) {
                    return Err(format!("t = {t} or y = {y} is not a finite number"));
                }
                if channels.len() != self.hello.channels.len() {
                    return Err(format!(
                        "{} channel values, but the hello names {}",
                        channels.len(),
                        self.hello.channels.len()
                    ));
                }
                if let Some(i) = channels.iter().position(|c| !c.is_finite()) {
                    return Err(format!(
                        "channel {} is not a finite number",
                        self.hello.channels[i]
                    ));
                }
                self.k = k;
                self.t = t;
                self.y = y;
                self.channels = channels;
                Ok(())
            }
            PlantMsg::Error { message } => Err(format!("the plant says: {message}")),
            other => Err(format!("expected a sample, got {}", encode(&other))),
        }
    }

    fn send(&mut self, msg: &HostMsg) -> Result<(), String> {
        let Some(stdin) = self.stdin.as_mut() else {
            return Err("its input is closed".to_string());
        };
        let mut line = encode(msg);
        line.push('\n');
        stdin
            .write_all(line.as_bytes())
            .and_then(|()| stdin.flush())
            .map_err(|e| self.gone(&format!("cannot write to it ({e})")))
    }

    /// Why the process is not answering: its exit status if it has exited.
    fn gone(&mut self, fallback: &str) -> String {
        if let Some(child) = self.child.as_mut() {
            // Give a dying process a moment to be reaped so its status can be named.
            for _ in 0..20 {
                if let Ok(Some(status)) = child.try_wait() {
                    return format!("the process exited ({status})");
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        fallback.to_string()
    }

    fn receive(&mut self, timeout: Duration) -> Result<PlantMsg, String> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(Line::Text(s)) => {
                    if s.trim().is_empty() {
                        continue;
                    }
                    return decode_plant(&s);
                }
                Ok(Line::Eof) | Err(RecvTimeoutError::Disconnected) => {
                    return Err(self.gone("it closed its output"));
                }
                Ok(Line::Failed(why)) => return Err(format!("it wrote {why}")),
                Err(RecvTimeoutError::Timeout) => {
                    return Err(format!(
                        "no reply within {} s",
                        crate::experiment::format_f64(timeout.as_secs_f64())
                    ));
                }
            }
        }
    }

    /// Send the safe input and close: `close` message, end of stdin, wait up to
    /// [`CLOSE_WAIT`], then kill. Idempotent.
    pub fn close(&mut self) {
        if let Some(mut stdin) = self.stdin.take() {
            let mut line = encode(&HostMsg::Close { u: self.safe });
            line.push('\n');
            let _ = stdin
                .write_all(line.as_bytes())
                .and_then(|()| stdin.flush());
        }
        if let Some(mut child) = self.child.take() {
            let deadline = Instant::now() + CLOSE_WAIT;
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => return,
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(5));
                    }
                    _ => {
                        let _ = child.kill();
                        let _ = child.wait();
                        return;
                    }
                }
            }
        }
    }

    /// `name (exec: command)`, whether a rerun reproduces the data bit for bit, and the
    /// declared input unit and measurement calibration when the hello gives them.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "{} (exec: {}){}",
            self.hello.name,
            self.command.line,
            if self.hello.reproducible {
                ", a deterministic simulator"
            } else {
                ", not reproducible bit for bit"
            }
        );
        if let Some(u) = &self.hello.input.unit {
            s.push_str(&format!("; input in {u}"));
        }
        match (&self.hello.output.unit, &self.hello.output.calibration) {
            (Some(u), Some(c)) => s.push_str(&format!("; output in {u}, {c}")),
            (Some(u), None) => s.push_str(&format!("; output in {u}")),
            (None, Some(c)) => s.push_str(&format!("; output: {c}")),
            (None, None) => {}
        }
        s
    }

    /// The safe input sent on close.
    pub fn safe_input(&self) -> f64 {
        self.safe
    }
}

impl Drop for ProcessPlant {
    fn drop(&mut self) {
        self.close();
    }
}

impl Plant for ProcessPlant {
    fn input_range(&self) -> Option<(f64, f64)> {
        Some((self.hello.input.min, self.hello.input.max))
    }

    fn channel_names(&self) -> Vec<String> {
        self.hello.channels.clone()
    }

    fn measure(&mut self, channels: &mut Vec<f64>) -> f64 {
        channels.clear();
        channels.extend_from_slice(&self.channels);
        self.y
    }

    fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError> {
        if !u.is_finite() {
            return Err(PlantError::BadInput(u));
        }
        self.check_ts(ts)
            .map_err(|e| PlantError::External(e.to_string()))?;
        let sent = self.clamp_input(u);
        if sent != u {
            self.clamped += 1;
        }
        self.last_u = Some(sent);
        let k = self.k;
        let timeout = self.opts.step_timeout;
        let tip_force = self.pending_tip_force.take();
        self.exchange(
            HostMsg::Step {
                k,
                u: sent,
                tip_force,
            },
            k + 1,
            timeout,
        )
        .map_err(|e| PlantError::External(e.to_string()))?;
        self.round_trips += 1;
        Ok(())
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn provenance(&self) -> Option<String> {
        Some(self.describe())
    }

    /// Sent with the next step when the hello declares `tip_force`; refused otherwise.
    fn set_tip_force(&mut self, force: [f64; 2]) -> bool {
        if !self.hello.tip_force || !force.iter().all(|f| f.is_finite()) {
            return false;
        }
        self.pending_tip_force = Some(force);
        true
    }
}
