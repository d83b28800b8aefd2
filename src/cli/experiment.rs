//! `softpid experiment`: run a PRBS design (or replay a recorded input) on a finger and write
//! the dataset as CSV or MAT (docs/architecture.md §5).
//!
//! Order of work, so that bad input never costs a simulation and never touches the output:
//! parse and check every flag, load the finger and apply `--set`, build and validate the
//! design (or read `--input-from`), check the output directory; then print the design
//! warnings to stderr, run, and write the file atomically (temporary file + rename).

use std::path::{Path, PathBuf};

use clap::ValueEnum;

use super::CliError;
use crate::experiment::{
    self, CheckParams, Dataset, DesignError, PrbsDesign, PrbsKind, ReadOptions, check_design,
    input_stats,
};
use crate::external::{ExternalOptions, PlantSource, ProcessPlant};
use crate::plant::{Finger, FingerDef, SimSettings};
use std::time::Duration;

/// Sequence kind of `--kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Kind {
    /// Random binary sequence: a seeded fair coin per hold block.
    Random,
    /// Maximum-length LFSR sequence, clocked every `--hold` s.
    Mls,
}

/// Output format of `--format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// `t,u,y,q1…,tip_x,tip_y` with `#` metadata comments.
    Csv,
    /// MAT-file level 5 (MATLAB `load`).
    Mat,
}

/// Default register length of `--kind mls`.
pub const DEFAULT_REGISTER_LENGTH: u32 = 7;
/// Default model order of the persistence-of-excitation check (top of identify's 1..10).
pub const DEFAULT_CHECK_ORDER: usize = 10;

/// `softpid experiment`'s flags, boxed so the subcommand enum stays small.
pub type Args = super::Boxed<Flags>;

/// Flags of `softpid experiment` (docs/architecture.md §5). Defaults are the thesis design: 2.5 s at
/// 27.5, then a random binary sequence 25/30 with hold 0.1 s for 8 s, seed 1, ts = 0.01 s.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    softpid experiment --out prbs.csv\n  \
    softpid experiment --kind mls --register-length 6 --hold 0.05 --format mat --out mls.mat\n  \
    softpid experiment --input-from prbs_seed1.csv --held-before --out replay.csv\n  \
    softpid experiment --set joints.stiffness=200 --seed 3 --out stiff.csv")]
pub struct Flags {
    /// Finger definition (TOML); default: the built-in somo-finger.toml.
    #[arg(long, value_name = "F.toml")]
    pub finger: Option<PathBuf>,
    /// Override one finger field for this run, e.g. `joints.stiffness=200` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Sequence kind.
    #[arg(long, value_enum, default_value_t = Kind::Random)]
    pub kind: Kind,
    /// Low input level [default: 25].
    #[arg(long, allow_negative_numbers = true)]
    pub low: Option<f64>,
    /// High input level [default: 30].
    #[arg(long, allow_negative_numbers = true)]
    pub high: Option<f64>,
    /// Hold time of the random sequence / clock period of the MLS, s [default: 0.1].
    #[arg(long, allow_negative_numbers = true)]
    pub hold: Option<f64>,
    /// LFSR register length n, 2..=31 (`--kind mls`; period 2ⁿ−1 clocks) [default: 7].
    #[arg(long)]
    pub register_length: Option<u32>,
    /// Length of the sequence after the warm-up, s [default: 8; mls: one period].
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Warm-up at a constant level, logged and marked as excluded, s [default: 2.5].
    /// With --input-from: how many seconds of the recording to mark as warm-up.
    #[arg(long, allow_negative_numbers = true)]
    pub warmup: Option<f64>,
    /// Input level during the warm-up [default: 27.5].
    #[arg(long, allow_negative_numbers = true)]
    pub warmup_level: Option<f64>,
    /// Sample time, s [default: 0.01]. With --input-from: the file's sample time, needed only
    /// when it has no `t` column (otherwise it must agree with the file).
    #[arg(long, allow_negative_numbers = true)]
    pub ts: Option<f64>,
    /// Seed of the random sequence (`--kind random`) [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Replay the input column of a recorded dataset instead of a design.
    #[arg(long, value_name = "FILE.csv", conflicts_with_all = [
        "kind", "low", "high", "hold", "register_length", "duration", "warmup_level", "seed"
    ])]
    pub input_from: Option<PathBuf>,
    /// The --input-from file holds in row k the input held during (t_{k-1}, t_k] (PyBullet/SoMo
    /// logs): shift it one row earlier, dropping the last row.
    #[arg(long, requires = "input_from")]
    pub held_before: bool,
    /// Model order the design must support (persistence-of-excitation check only).
    #[arg(long, default_value_t = DEFAULT_CHECK_ORDER)]
    pub order: usize,
    /// Simulate with the fine reference setting (PyBullet's scheme at 0.1 ms; slower).
    #[arg(long)]
    pub fine: bool,
    /// The plant: `finger` (the built-in simulation, default) or `exec:"COMMAND ARGS"`, a plant
    /// process speaking the plant protocol (docs/architecture.md §3.11), e.g.
    /// `exec:"python examples/plants/pybullet_finger.py"`.
    #[arg(long, value_name = "finger|exec:CMD", default_value = "finger")]
    pub plant: String,
    /// Longest wait for each reply of an external plant, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub plant_timeout: f64,
    /// Output format; default from the --out extension (`.mat` → mat, otherwise csv).
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Output file.
    #[arg(long, value_name = "DATA.csv")]
    pub out: PathBuf,
}

/// The command-line flag of a design field.
fn flag(field: &str) -> &'static str {
    match field {
        "ts" => "--ts",
        "hold" => "--hold",
        "duration" => "--duration",
        "warmup" => "--warmup",
        "low" => "--low",
        "high" => "--high",
        "warmup_level" => "--warmup-level",
        "register_length" => "--register-length",
        _ => "the design",
    }
}

fn design_error(e: &DesignError) -> CliError {
    let f = match e {
        DesignError::NotFinite { field, .. }
        | DesignError::NotPositive { field, .. }
        | DesignError::Negative { field, .. }
        | DesignError::NotMultipleOfTs { field, .. }
        | DesignError::OutsideRange { field, .. } => flag(field),
        DesignError::LevelsNotOrdered { .. } => "--low/--high",
        DesignError::RegisterLength(_) => "--register-length",
        DesignError::TooManySamples { .. } => "--duration",
    };
    CliError::bad(format!("{f}: {e}"))
}

/// Build the design from the flags (thesis defaults for anything not given).
pub fn design_from_args(a: &Flags) -> Result<PrbsDesign, CliError> {
    let base = PrbsDesign::default();
    let kind = match a.kind {
        Kind::Random => {
            if a.register_length.is_some() {
                return Err(CliError::bad(
                    "--register-length applies to --kind mls only",
                ));
            }
            PrbsKind::Random {
                seed: a.seed.unwrap_or(1),
            }
        }
        Kind::Mls => {
            if a.seed.is_some() {
                return Err(CliError::bad(
                    "--seed applies to --kind random only (an MLS is deterministic)",
                ));
            }
            PrbsKind::Mls {
                register_length: a.register_length.unwrap_or(DEFAULT_REGISTER_LENGTH),
            }
        }
    };
    let mut d = PrbsDesign {
        kind,
        low: a.low.unwrap_or(base.low),
        high: a.high.unwrap_or(base.high),
        hold: a.hold.unwrap_or(base.hold),
        duration: base.duration,
        warmup: a.warmup.unwrap_or(base.warmup),
        warmup_level: a.warmup_level.unwrap_or(base.warmup_level),
        ts: a.ts.unwrap_or(base.ts),
    };
    d.duration = match (a.duration, d.mls_period()) {
        (Some(v), _) => v,
        (None, Some(period)) => period,
        (None, None) => base.duration,
    };
    d.validate().map_err(|e| design_error(&e))?;
    Ok(d)
}

/// Load the finger and apply the `--set` overrides; returns it with a name for the metadata.
fn finger_from_args(a: &Flags) -> Result<(FingerDef, String), CliError> {
    let mut def = match &a.finger {
        Some(p) => FingerDef::load(p)?,
        None => FingerDef::default_finger(),
    };
    let mut name = match &a.finger {
        Some(p) => format!("{} ({})", def.name, p.display()),
        None => def.name.clone(),
    };
    for kv in &a.set {
        let (k, v) = kv.split_once('=').ok_or_else(|| {
            CliError::bad(format!(
                "--set {kv}: expected KEY=VALUE, e.g. joints.stiffness=200"
            ))
        })?;
        def.set(k.trim(), v.trim())?;
    }
    if !a.set.is_empty() {
        name.push_str(&format!(" with --set {}", a.set.join(", ")));
    }
    Ok((def, name))
}

fn output_format(a: &Flags) -> Format {
    a.format.unwrap_or_else(|| {
        let mat = a
            .out
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mat"));
        if mat { Format::Mat } else { Format::Csv }
    })
}

/// Fail before simulating if the output cannot be written there.
fn check_output(out: &Path) -> Result<(), CliError> {
    if out.is_dir() {
        return Err(CliError::bad(format!(
            "--out {}: is a directory, expected a file name",
            out.display()
        )));
    }
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(CliError::bad(format!(
            "--out {}: the directory {} does not exist",
            out.display(),
            dir.display()
        )));
    }
    Ok(())
}

fn warn(msg: impl std::fmt::Display) {
    eprintln!("warning: {msg}");
}

/// The `.partial` file beside `out` (`prbs.csv` → `prbs.partial.csv`), where a run that
/// stopped early keeps its rows without touching `out`.
pub fn partial_path(out: &Path) -> PathBuf {
    let stem = out.file_stem().map_or_else(
        || "dataset".to_string(),
        |s| s.to_string_lossy().into_owned(),
    );
    let name = match out.extension() {
        Some(e) => format!("{stem}.partial.{}", e.to_string_lossy()),
        None => format!("{stem}.partial"),
    };
    out.with_file_name(name)
}

/// The external plant of `--plant exec:…`, started and checked against the run's sample time,
/// or `None` for the built-in finger.
pub fn external_plant(
    plant: &str,
    timeout: f64,
    ts: f64,
    safe: f64,
) -> Result<Option<ProcessPlant>, CliError> {
    let source = PlantSource::parse(plant).map_err(|e| CliError::bad(format!("--plant {e}")))?;
    let PlantSource::Exec(cmd) = source else {
        return Ok(None);
    };
    if !(timeout.is_finite() && timeout > 0.0) {
        return Err(CliError::bad(format!(
            "--plant-timeout {timeout}: give a positive number of seconds"
        )));
    }
    let opts = ExternalOptions {
        step_timeout: Duration::from_secs_f64(timeout),
        echo_stderr: true,
        ..ExternalOptions::default()
    };
    Ok(Some(ProcessPlant::start_for(&cmd, &opts, ts, safe)?))
}

/// The `--input-from` recording with `--held-before`, `--ts` and `--warmup` applied.
fn read_recorded(a: &Flags, path: &Path) -> Result<Dataset, CliError> {
    let opts = ReadOptions {
        held_before: a.held_before,
        ts: a.ts,
        warmup_s: a.warmup,
    };
    let mut recorded = experiment::read_csv(path, &opts)?;
    recorded.meta.source = path.display().to_string();
    Ok(recorded)
}

/// Refuse finger-only flags on an external plant.
fn finger_flags_unused(a: &Flags) -> Result<(), CliError> {
    let used = [
        ("--finger", a.finger.is_some()),
        ("--set", !a.set.is_empty()),
        ("--fine", a.fine),
    ];
    if let Some((flag, _)) = used.iter().find(|(_, on)| *on) {
        return Err(CliError::bad(format!(
            "{flag} applies to the built-in finger, not to --plant {}",
            a.plant
        )));
    }
    Ok(())
}

/// Write `data` in the chosen format.
fn write(data: &Dataset, format: Format, out: &Path) -> Result<(), CliError> {
    match format {
        Format::Csv => experiment::write_csv(data, out),
        Format::Mat => experiment::write_mat(data, out),
    }?;
    Ok(())
}

/// Run on an external plant: the design (or the replayed input) must lie in its declared
/// input range; the plant starts from its initial state (`reset` with no rest input); a
/// failure keeps the rows so far in the `.partial` file and exits 2.
fn run_external(a: &Flags, format: Format) -> Result<Dataset, CliError> {
    finger_flags_unused(a)?;
    let (u, ts, recorded, design) = if let Some(path) = &a.input_from {
        let recorded = read_recorded(a, path)?;
        (recorded.u.clone(), recorded.ts, Some(recorded), None)
    } else {
        let design = design_from_args(a)?;
        let params = CheckParams {
            timescale_s: None,
            model_order: Some(a.order),
            input_range: None,
        };
        for w in check_design(&design, &params).map_err(|e| design_error(&e))? {
            warn(w);
        }
        let u = design.samples().map_err(|e| design_error(&e))?;
        (u, design.ts, None, Some(design))
    };
    let safe = u
        .first()
        .copied()
        .unwrap_or(crate::sim::evaluate::DEFAULT_U0);
    let Some(mut plant) = external_plant(&a.plant, a.plant_timeout, ts, safe)? else {
        return Err(CliError::internal("external plant expected"));
    };
    let range = &plant.hello().input;
    if let Some(s) = input_stats(&u, ts)
        && (s.min < range.min || s.max > range.max)
    {
        return Err(CliError::bad(format!(
            "the input spans [{}, {}], outside plant `{}`'s input range [{}, {}]: change the levels or the plant",
            s.min,
            s.max,
            plant.name(),
            range.min,
            range.max
        )));
    }
    plant.reset(None)?;
    let name = plant.name().to_string();
    let result = match (&recorded, &design) {
        (Some(rec), _) => experiment::replay(&mut plant, rec, Some(&name), &mut |_, _| {}),
        (None, Some(d)) => experiment::run_design(&mut plant, d, Some(&name)),
        (None, None) => return Err(CliError::internal("no input to play")),
    };
    plant.close();
    match result {
        Ok(d) => {
            if plant.clamped() > 0 {
                warn(format!(
                    "{} inputs were clamped to the plant's declared range or rate",
                    plant.clamped()
                ));
            }
            Ok(d)
        }
        Err(experiment::RunError::Plant {
            source, partial, ..
        }) => {
            let kept = match partial {
                Some(d) => {
                    let path = partial_path(&a.out);
                    write(&d, format, &path)?;
                    format!(
                        "; the {} rows recorded before it are in {} (marked partial)",
                        d.len(),
                        path.display()
                    )
                }
                None => "; no row was recorded".to_string(),
            };
            Err(CliError::bad(format!("{source}{kept}")))
        }
        Err(e) => Err(e.into()),
    }
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    let a = &*args.flags;
    let format = output_format(a);
    check_output(&a.out)?;
    if a.plant.trim() != "finger" {
        let data = run_external(a, format)?;
        write(&data, format, &a.out)?;
        return report_written(a, &data);
    }
    let (def, finger_name) = finger_from_args(a)?;
    let settings = if a.fine {
        SimSettings::fine()
    } else {
        SimSettings::default()
    };
    let mut finger = Finger::new(&def, &settings)?;

    let data: Dataset = if let Some(path) = &a.input_from {
        let recorded = read_recorded(a, path)?;
        super::plausibility::replay(&def, &settings, &recorded);
        if let (Some((lo, hi)), Some(s)) =
            (def.input_range(), input_stats(&recorded.u, recorded.ts))
            && (s.min < lo || s.max > hi)
        {
            warn(format!(
                "the recorded input spans [{}, {}], outside the actuator range [{lo}, {hi}]: it will saturate",
                s.min, s.max
            ));
        }
        experiment::replay(&mut finger, &recorded, Some(&finger_name), &mut |_, _| {})
            .map_err(CliError::internal)?
    } else {
        let design = design_from_args(a)?;
        let timescale = match finger.modal_frequencies_hz(0.5 * (design.low + design.high)) {
            Ok(f) => f.first().copied().filter(|f| *f > 0.0).map(|f| 1.0 / f),
            Err(e) => {
                warn(format!(
                    "no modal frequencies for the hold-time check ({e}); check skipped"
                ));
                None
            }
        };
        let params = CheckParams {
            timescale_s: timescale,
            model_order: Some(a.order),
            input_range: def.input_range(),
        };
        // A level outside the finger's input range is refused (docs/architecture.md §3.12).
        design
            .check_range(def.input_range())
            .map_err(|e| design_error(&e))?;
        for w in check_design(&design, &params).map_err(|e| design_error(&e))? {
            warn(w);
        }
        super::plausibility::experiment(&def, &settings, &design);
        experiment::run_design(&mut finger, &design, Some(&finger_name))
            .map_err(CliError::internal)?
    };

    write(&data, format, &a.out)?;
    report_written(a, &data)
}

fn report_written(a: &Flags, data: &Dataset) -> Result<(), CliError> {
    let names: Vec<&str> = data.channels.iter().map(|c| c.name.as_str()).collect();
    println!(
        "wrote {}: {} rows ({} warm-up), ts = {} s, columns t,u,y{}{}",
        a.out.display(),
        data.len(),
        data.warmup,
        data.ts,
        if names.is_empty() { "" } else { "," },
        names.join(",")
    );
    Ok(())
}
