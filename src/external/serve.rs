//! The plant side of the protocol (docs/architecture.md §3.11) for plants written in Rust:
//! [`serve`] speaks it over any reader/writer pair around a [`Plant`] built by a factory, with
//! injectable [`Fault`]s so softpid's error paths can be exercised (`softpid plant`).
//!
//! Timing is the protocol's: after a `reset` the plant is measured at t₀ = 0 and that sample
//! (k = 0) is sent; each `step {k, u}` holds u for one sample (`advance(u, ts)`) and sends the
//! measurement at t_{k+1} = (k+1)·ts. Times are computed, not accumulated.

use std::io::{BufRead, Write};
use std::time::Duration;

use super::protocol::{Hello, HostMsg, PlantMsg, decode_host, encode};
use crate::plant::Plant;

/// A fault injected into a served plant, at a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// Reply to step k after sleeping this long.
    Late {
        /// The step whose reply is late.
        k: usize,
        /// The delay.
        delay: Duration,
    },
    /// Write a line that is not JSON instead of the reply to step k.
    Garbage {
        /// The step.
        k: usize,
    },
    /// Exit (code 3) when step k arrives, without replying.
    Exit {
        /// The step.
        k: usize,
    },
    /// Reply to step k with a protocol `error` message.
    Error {
        /// The step.
        k: usize,
    },
    /// Declare twice the true sample time in the hello.
    WrongTs,
    /// Write a line to stderr at every step (never fatal).
    Chatter,
}

impl Fault {
    /// Parse `late@K[:SECONDS]`, `garbage@K`, `exit@K`, `error@K`, `wrong-ts`, `chatter`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (kind, at) = match s.split_once('@') {
            Some((a, b)) => (a, Some(b)),
            None => (s, None),
        };
        let k_of = |at: Option<&str>| -> Result<usize, String> {
            let at = at.ok_or_else(|| format!("`{s}`: say at which step, e.g. {kind}@100"))?;
            let k = at.split(':').next().unwrap_or(at);
            k.parse()
                .map_err(|_| format!("`{s}`: `{k}` is not a sample index"))
        };
        Ok(match kind {
            "late" => {
                let delay = match at.and_then(|a| a.split_once(':')) {
                    Some((_, secs)) => secs
                        .parse::<f64>()
                        .ok()
                        .filter(|d| d.is_finite() && *d >= 0.0)
                        .ok_or_else(|| format!("`{s}`: `{secs}` is not a delay in seconds"))?,
                    None => 60.0,
                };
                Fault::Late {
                    k: k_of(at)?,
                    delay: Duration::from_secs_f64(delay),
                }
            }
            "garbage" => Fault::Garbage { k: k_of(at)? },
            "exit" => Fault::Exit { k: k_of(at)? },
            "error" => Fault::Error { k: k_of(at)? },
            "wrong-ts" => Fault::WrongTs,
            "chatter" => Fault::Chatter,
            _ => {
                return Err(format!(
                    "`{s}` is not a fault: late@K[:S], garbage@K, exit@K, error@K, wrong-ts or chatter"
                ));
            }
        })
    }
}

/// How a served session ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Served {
    /// softpid sent `close` (or closed the pipe).
    Closed,
    /// An injected [`Fault::Exit`]: the caller exits with code 3.
    FaultExit,
}

fn sample<P: Plant>(plant: &mut P, k: usize, ts: f64, buf: &mut Vec<f64>) -> PlantMsg {
    let y = plant.measure(buf);
    PlantMsg::Sample {
        k,
        t: k as f64 * ts,
        y,
        channels: buf.clone(),
    }
}

fn write_line(out: &mut dyn Write, msg: &PlantMsg) -> std::io::Result<()> {
    let mut line = encode(msg);
    line.push('\n');
    out.write_all(line.as_bytes())?;
    out.flush()
}

/// Serve the protocol on `input`/`output`: send `hello`, then answer resets (`make(rest)`
/// builds the plant at rest at `rest`, or in its initial state for `None`), steps and close.
/// `log` receives the stderr lines (chatter). Returns on close, end of input, or an exit fault.
pub fn serve<P: Plant>(
    hello: &Hello,
    make: &mut dyn FnMut(Option<f64>) -> Result<P, String>,
    faults: &[Fault],
    input: &mut dyn BufRead,
    output: &mut dyn Write,
    log: &mut dyn Write,
) -> std::io::Result<Served> {
    let ts = hello.ts;
    let mut announced = hello.clone();
    if faults.contains(&Fault::WrongTs) {
        announced.ts = 2.0 * ts;
    }
    let chatter = faults.contains(&Fault::Chatter);
    write_line(output, &PlantMsg::Hello(announced))?;
    let mut plant: Option<P> = None;
    let mut buf = Vec::new();
    let mut line = String::new();
    loop {
        line.clear();
        if input.read_line(&mut line)? == 0 {
            return Ok(Served::Closed);
        }
        if line.trim().is_empty() {
            continue;
        }
        let msg = match decode_host(&line) {
            Ok(m) => m,
            Err(e) => {
                write_line(output, &PlantMsg::Error { message: e })?;
                continue;
            }
        };
        let reply = match msg {
            HostMsg::Reset { rest } => match make(rest) {
                Ok(mut p) => {
                    let s = sample(&mut p, 0, ts, &mut buf);
                    plant = Some(p);
                    s
                }
                Err(message) => PlantMsg::Error { message },
            },
            HostMsg::Step { k, u, tip_force } => {
                if chatter {
                    writeln!(log, "step {k}: u = {u}")?;
                }
                for f in faults {
                    match *f {
                        Fault::Late { k: at, delay } if at == k => std::thread::sleep(delay),
                        Fault::Exit { k: at } if at == k => return Ok(Served::FaultExit),
                        _ => {}
                    }
                }
                if faults.contains(&Fault::Garbage { k }) {
                    output.write_all(b"this is not a protocol line\n")?;
                    output.flush()?;
                    continue;
                }
                if faults.contains(&Fault::Error { k }) {
                    write_line(
                        output,
                        &PlantMsg::Error {
                            message: format!("injected fault at step {k}"),
                        },
                    )?;
                    continue;
                }
                match plant.as_mut() {
                    None => PlantMsg::Error {
                        message: "a step before the first reset".to_string(),
                    },
                    Some(p) => {
                        if tip_force.is_some_and(|f| !p.set_tip_force(f)) {
                            PlantMsg::Error {
                                message: format!(
                                    "step {k}: this plant takes no tip force (its hello does not declare one)"
                                ),
                            }
                        } else {
                            match p.advance(u, ts) {
                                Ok(()) => sample(p, k + 1, ts, &mut buf),
                                Err(e) => PlantMsg::Error {
                                    message: e.to_string(),
                                },
                            }
                        }
                    }
                }
            }
            HostMsg::Close { .. } => {
                write_line(output, &PlantMsg::Bye)?;
                return Ok(Served::Closed);
            }
        };
        write_line(output, &reply)?;
    }
}
