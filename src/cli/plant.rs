//! `softpid plant`: serve a plant over the plant protocol on stdin/stdout (docs/architecture.md
//! §3.11): the built-in finger (or `--finger`, edited by `--set`), or an identified model about
//! an operating point (`--model`). It is the reference implementation of the plant side, a
//! stand-in for PyBullet or a real finger in `--plant exec:"softpid plant …"` runs, and, with
//! `--fault`, the test plant of softpid's error handling (late reply, garbage line, early exit,
//! protocol error, wrong sample time, stderr chatter).
//!
//! Units: `--ts` in s, inputs in actuation units, y = ΔR in cm. A model plant is
//! [`crate::sim::ModelPlant`] at rest at (u₀, y₀); a reset at rest u starts it at
//! (u, y₀ + G(1)·(u − u₀)), the same rest for a linear model. A finger plant resets to
//! `Finger::new` (the straight finger, as an experiment starts) or `Finger::at_rest(u)`.

use std::io::Write;
use std::path::PathBuf;

use super::CliError;
use crate::external::{Fault, Hello, InputSpec, OutputSpec, PROTOCOL_VERSION, Served, serve};
use crate::ident::Model;
use crate::plant::{Finger, Plant, SimSettings};
use crate::sim::ModelPlant;

/// `softpid plant`'s flags, boxed so the subcommand enum stays small.
pub type Args = super::Boxed<Flags>;

/// Flags of `softpid plant`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    softpid experiment --plant exec:\"softpid plant\" --out prbs.csv\n  \
    softpid plant --model armax4.json --u0 27.5 --y0 1.27 --fault late@300:10")]
pub struct Flags {
    /// Serve this model (JSON, docs/architecture.md §5) instead of the finger.
    #[arg(long, value_name = "M.json", conflicts_with_all = ["finger", "set", "fine"])]
    pub model: Option<PathBuf>,
    /// Finger definition (TOML); default: the built-in somo-finger.toml.
    #[arg(long, value_name = "F.toml")]
    pub finger: Option<PathBuf>,
    /// Override one finger field, e.g. `joints.stiffness=200` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Simulate the finger with the fine reference setting (PyBullet's scheme at 0.1 ms).
    #[arg(long)]
    pub fine: bool,
    /// Sample time, s (a model plant: the model's own).
    #[arg(long, default_value_t = 0.01)]
    pub ts: f64,
    /// Operating input of the model plant.
    #[arg(long, default_value_t = crate::sim::evaluate::DEFAULT_U0, allow_negative_numbers = true)]
    pub u0: f64,
    /// Output of the model plant at rest at u0, cm.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub y0: f64,
    /// Declared input range LO,HI [default: the finger's actuator range, else 0,40].
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    pub range: Option<String>,
    /// Declared input rate limit, units per second.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Declared safe input [default: softpid's operating input].
    #[arg(long, allow_negative_numbers = true)]
    pub safe: Option<f64>,
    /// Name in the hello.
    #[arg(long)]
    pub name: Option<String>,
    /// Inject a fault (repeatable): late@K[:SECONDS], garbage@K, exit@K, error@K, wrong-ts,
    /// chatter.
    #[arg(long, value_name = "FAULT")]
    pub fault: Vec<String>,
}

fn parse_range(s: &str) -> Result<(f64, f64), CliError> {
    let bad = || CliError::bad(format!("--range expects LO,HI with LO < HI, got `{s}`"));
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let lo: f64 = a.trim().parse().map_err(|_| bad())?;
    let hi: f64 = b.trim().parse().map_err(|_| bad())?;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad());
    }
    Ok((lo, hi))
}

fn serve_stdio<P: Plant>(
    hello: &Hello,
    make: &mut dyn FnMut(Option<f64>) -> Result<P, String>,
    faults: &[Fault],
) -> Result<(), CliError> {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let stdout = std::io::stdout();
    let mut output = stdout.lock();
    let mut log = std::io::stderr();
    match serve(hello, make, faults, &mut input, &mut output, &mut log) {
        Ok(Served::Closed) => Ok(()),
        Ok(Served::FaultExit) => {
            let _ = log.write_all(b"injected fault: exiting without a reply\n");
            std::process::exit(3)
        }
        // softpid went away (a closed pipe): nothing to answer.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::internal(format!("plant protocol I/O: {e}"))),
    }
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    let a = &*args.flags;
    let faults = a
        .fault
        .iter()
        .map(|f| Fault::parse(f).map_err(|e| CliError::bad(format!("--fault {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(r) = a.rate
        && !(r.is_finite() && r > 0.0)
    {
        return Err(CliError::bad(format!(
            "--rate {r}: the rate limit must be a positive number"
        )));
    }
    let range = a.range.as_deref().map(parse_range).transpose()?;
    let input = |default: Option<(f64, f64)>| {
        let (min, max) = range.or(default).unwrap_or((0.0, 40.0));
        InputSpec {
            min,
            max,
            rate: a.rate,
            safe: a.safe,
            unit: None,
        }
    };
    if let Some(path) = &a.model {
        let model: Model = super::tune::load_model(path)?;
        let (u0, y0) = (a.u0, a.y0);
        // Validate the operating point once, so a bad one fails here rather than at reset.
        ModelPlant::new(&model, u0, y0)
            .map_err(|e| CliError::bad(format!("--model {}: {e}", path.display())))?;
        // G(1) = B(1)/A(1); an integrating model (A(1) = 0) rests where it was.
        let a1: f64 = model.a.iter().sum();
        let g = (a1.abs() > 1e-12).then(|| model.b.iter().sum::<f64>() / a1);
        let hello = Hello {
            protocol: PROTOCOL_VERSION,
            name: a
                .name
                .clone()
                .unwrap_or_else(|| format!("model {}", path.display())),
            ts: model.ts,
            input: input(None),
            output: OutputSpec {
                unit: Some("cm".into()),
                calibration: Some(format!("the model's output about y0 = {y0} cm")),
            },
            channels: vec![],
            reproducible: true,
            tip_force: false,
        };
        hello.validate().map_err(CliError::bad)?;
        let mut make = |rest: Option<f64>| match rest {
            None => ModelPlant::new(&model, u0, y0).map_err(|e| e.to_string()),
            Some(u) => {
                let y = y0 + g.unwrap_or(0.0) * (u - u0);
                ModelPlant::new(&model, u, y).map_err(|e| e.to_string())
            }
        };
        return serve_stdio(&hello, &mut make, &faults);
    }
    if !(a.ts.is_finite() && a.ts > 0.0) {
        return Err(CliError::bad(format!(
            "--ts {}: the sample time must be positive",
            a.ts
        )));
    }
    let def = super::simulate::finger_def(a.finger.as_deref(), &a.set)?;
    let settings = if a.fine {
        SimSettings::fine()
    } else {
        SimSettings::default()
    };
    // Build once to report a bad finger before the hello.
    let probe = Finger::new(&def, &settings)?;
    let hello = Hello {
        protocol: PROTOCOL_VERSION,
        name: a
            .name
            .clone()
            .unwrap_or_else(|| format!("softpid finger {}", def.name)),
        ts: a.ts,
        input: input(def.input_range()),
        output: OutputSpec {
            unit: Some("cm".into()),
            calibration: Some("ΔR of the pseudo-rigid-body chain (thesis formula)".into()),
        },
        channels: probe.channel_names(),
        reproducible: true,
        tip_force: true,
    };
    hello.validate().map_err(CliError::bad)?;
    let mut make = |rest: Option<f64>| match rest {
        None => Finger::new(&def, &settings).map_err(|e| e.to_string()),
        Some(u) => Finger::at_rest(&def, &settings, u).map_err(|e| e.to_string()),
    };
    serve_stdio(&hello, &mut make, &faults)
}
