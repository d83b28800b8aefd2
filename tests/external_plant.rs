//! External plants over the plant protocol (docs/architecture.md §3.11), with `softpid plant` as
//! the test plant process: an experiment and a closed loop on a model served over the protocol
//! equal the in-process runs; every injected fault (late reply, garbage line, early exit,
//! protocol error, wrong sample time) gives one sentence naming the plant and the sample, exit
//! 2, the rows so far kept in a `.partial` file, and no hang (every wait is bounded). The
//! PyBullet adapter (`examples/plants/pybullet_finger.py`) replays the reference PRBS record
//! and qualifies the example session's controller (the thesis run, the contact, the three
//! steps); the qualification over the protocol on the served finger equals the in-process one
//! bit for bit, case by case.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use softpid::control::Pid;
use softpid::experiment::{PrbsDesign, ReadOptions, read_csv, run_design};
use softpid::external::{
    ExternalOptions, PlantCommand, ProcessPlant, check::verdict, run_closed_loop,
};
use softpid::sim::{ModelPlant, RunOutcome, Scenario, simulate_model};

const BIN: &str = env!("CARGO_BIN_EXE_softpid");
const U0: f64 = 27.5;
const Y0: f64 = 1.27;

fn model_path() -> String {
    common::closedloop("armax2").display().to_string()
}

/// `exec:` line of the model served by `softpid plant`, with extra flags.
fn model_plant(extra: &str) -> String {
    format!(
        "exec:{BIN} plant --model {} --u0 {U0} --y0 {Y0} {extra}",
        model_path()
    )
}

fn spawn(spec: &str) -> ProcessPlant {
    let cmd = PlantCommand::parse(spec).unwrap();
    ProcessPlant::spawn(&cmd, &ExternalOptions::default(), U0).unwrap()
}

fn softpid(args: &[&str], dir: &Path) -> (Output, Duration) {
    let start = Instant::now();
    let o = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (o, start.elapsed())
}

/// `softpid simulate --session sessions/example.json --plant PLANT --qualify EXTRA…` in `dir`.
fn qualify_example(plant: &str, extra: &[&str], dir: &Path) -> Output {
    let session = common::root().join("sessions/example.json");
    let mut args = vec![
        "simulate",
        "--session",
        session.to_str().unwrap(),
        "--plant",
        plant,
        "--qualify",
    ];
    args.extend_from_slice(extra);
    softpid(&args, dir).0
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn an_experiment_on_the_served_model_equals_the_in_process_run() {
    let model = common::closedloop_model("armax2");
    let design = PrbsDesign::default();
    let local = run_design(&mut ModelPlant::new(&model, U0, Y0).unwrap(), &design, None).unwrap();
    let mut plant = spawn(&model_plant(""));
    plant.reset(None).unwrap();
    let remote = run_design(&mut plant, &design, None).unwrap();
    assert_eq!(remote.len(), local.len());
    assert_eq!(remote.u, local.u);
    let worst = remote
        .y
        .iter()
        .zip(&local.y)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-12, "largest difference {worst:e} cm");
    let prov = remote.meta.plant.as_deref().unwrap();
    assert!(
        prov.contains("exec:") && prov.contains("a deterministic simulator"),
        "{prov}"
    );
    assert_eq!(plant.round_trips(), local.len());
}

#[test]
fn the_cli_experiment_on_the_served_finger_writes_the_same_rows_as_the_built_in_finger() {
    let dir = tempfile::tempdir().unwrap();
    let (o, _) = softpid(&["experiment", "--out", "a.csv"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let plant = format!("exec:{BIN} plant");
    let (o, _) = softpid(
        &["experiment", "--plant", &plant, "--out", "b.csv"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let a = read_csv(&dir.path().join("a.csv"), &ReadOptions::default()).unwrap();
    let b = read_csv(&dir.path().join("b.csv"), &ReadOptions::default()).unwrap();
    assert_eq!((a.y.clone(), a.u.clone()), (b.y.clone(), b.u.clone()));
    assert_eq!(a.channels, b.channels);
    assert!(a.meta.plant.is_none());
    assert!(
        b.meta
            .plant
            .unwrap()
            .starts_with("softpid finger somo-finger (exec:")
    );
}

#[test]
fn a_closed_loop_on_the_served_model_equals_the_in_process_loop() {
    let model = common::closedloop_model("armax2");
    let cfg = softpid::control::PidConfig::thesis(66.576626, 816.437643, 1.357252, model.ts);
    let pid = Pid::new(cfg).unwrap();
    let mut plant = spawn(&model_plant(""));
    let (ev, rest) =
        run_closed_loop(&mut plant, &pid, U0, &Scenario::thesis, &mut |_, _| {}).unwrap();
    assert_eq!(rest, Y0, "the model plant rests at y0 at u0");
    let local = simulate_model(&model, U0, Y0, &pid, &Scenario::thesis(Y0)).unwrap();
    assert_eq!(ev.trace.status, RunOutcome::Finished);
    assert_eq!(ev.trace.samples.len(), local.trace.samples.len());
    let worst = ev
        .trace
        .samples
        .iter()
        .zip(&local.trace.samples)
        .map(|(a, b)| (a.y - b.y).abs().max((a.u - b.u).abs()))
        .fold(0.0, f64::max);
    assert!(worst <= 1e-12, "largest difference {worst:e}");
    assert_eq!(ev.metrics.stable, local.metrics.stable);
    // A second run on the same process after a reset gives the same trace.
    let (again, _) =
        run_closed_loop(&mut plant, &pid, U0, &Scenario::thesis, &mut |_, _| {}).unwrap();
    assert_eq!(again.trace, ev.trace);
    assert!(!verdict(&ev.metrics, None).is_empty());
}

/// Run `softpid experiment` on the model plant with `fault`; returns (output, wall time).
fn experiment_with_fault(dir: &Path, fault: &str) -> (Output, Duration) {
    let plant = model_plant(&format!("--fault {fault}"));
    softpid(
        &[
            "experiment",
            "--plant",
            &plant,
            "--plant-timeout",
            "0.5",
            "--out",
            "prbs.csv",
        ],
        dir,
    )
}

/// The checks every fault at step 300 shares: exit 2, one sentence naming the plant and
/// sample 301, no output file, the 300 rows before it kept and marked partial, and well under
/// the fault's own delay.
fn assert_fault_kept_the_rows(fault: &str, says: &str) {
    let dir = tempfile::tempdir().unwrap();
    let (o, took) = experiment_with_fault(dir.path(), fault);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{fault}: {e}");
    let last = e.lines().last().unwrap();
    assert!(last.starts_with("error: "), "{fault}: {e}");
    assert!(
        last.contains("plant `model ") && last.contains("at sample 301"),
        "{fault}: {last}"
    );
    assert!(last.contains(says), "{fault}: {last}");
    assert!(
        last.contains("prbs.partial.csv (marked partial)"),
        "{fault}: {last}"
    );
    assert!(
        !dir.path().join("prbs.csv").exists(),
        "{fault}: no complete dataset"
    );
    let d = read_csv(
        &dir.path().join("prbs.partial.csv"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(d.len(), 301, "{fault}: rows 0..=300 were measured");
    assert!(
        d.meta
            .partial
            .as_deref()
            .unwrap()
            .starts_with("stopped after 301 of 1050 rows"),
        "{fault}: {:?}",
        d.meta.partial
    );
    assert!(took < Duration::from_secs(20), "{fault}: took {took:?}");
}

#[test]
fn a_late_reply_stops_at_the_timeout_and_keeps_the_rows() {
    assert_fault_kept_the_rows("late@300:30", "no reply within 0.5 s");
}

#[test]
fn a_garbage_line_stops_the_run_and_keeps_the_rows() {
    assert_fault_kept_the_rows(
        "garbage@300",
        "`this is not a protocol line` is not a protocol message",
    );
}

#[test]
fn a_plant_that_exits_stops_the_run_and_keeps_the_rows() {
    assert_fault_kept_the_rows("exit@300", "the process exited");
}

#[test]
fn a_protocol_error_from_the_plant_stops_the_run_and_keeps_the_rows() {
    assert_fault_kept_the_rows("error@300", "the plant says: injected fault at step 300");
}

#[test]
fn a_plant_at_another_sample_time_is_refused_before_any_input() {
    let dir = tempfile::tempdir().unwrap();
    let (o, took) = experiment_with_fault(dir.path(), "wrong-ts");
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("runs at ts = 0.02 s but this run needs ts = 0.01 s"),
        "{e}"
    );
    assert!(!dir.path().join("prbs.csv").exists());
    assert!(!dir.path().join("prbs.partial.csv").exists());
    assert!(took < Duration::from_secs(10), "took {took:?}");
}

#[test]
fn a_plant_writing_to_stderr_is_logged_not_fatal() {
    let dir = tempfile::tempdir().unwrap();
    let (o, _) = experiment_with_fault(dir.path(), "chatter");
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("plant ") && e.contains(": step 17: u = 27.5"),
        "{e}"
    );
    assert!(dir.path().join("prbs.csv").exists());
}

#[test]
fn a_command_that_does_not_exist_or_is_not_a_plant_is_one_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let (o, took) = softpid(
        &[
            "experiment",
            "--plant",
            "exec:/nonexistent/plant --x",
            "--out",
            "a.csv",
        ],
        dir.path(),
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.starts_with("error: plant `/nonexistent/plant --x`: cannot start it"),
        "{e}"
    );
    // `true` exits at once without a hello.
    let (o, _) = softpid(
        &["experiment", "--plant", "exec:true", "--out", "a.csv"],
        dir.path(),
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("plant `true`: no hello"), "{e}");
    assert!(took < Duration::from_secs(10));
    let (o, _) = softpid(
        &["experiment", "--plant", "exec:\"unclosed", "--out", "a.csv"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unclosed quote"), "{}", stderr(&o));
}

#[test]
fn a_closed_loop_whose_plant_exits_reports_the_sample_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let plant = model_plant("--fault exit@500");
    let (o, took) = softpid(
        &[
            "simulate",
            "--model",
            &model_path(),
            "--gains",
            "66.576626,816.437643,1.357252",
            "--extra-integrator",
            "--plant",
            &plant,
            "--json",
        ],
        dir.path(),
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("at sample 501") && e.contains("the process exited"),
        "{e}"
    );
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["stable"], false, "a failed run never counts as stable");
    assert!(doc["failure"].as_str().unwrap().contains("sample 501"));
    assert!(took < Duration::from_secs(20));
}

#[test]
fn inputs_are_clamped_to_the_declared_range_before_they_are_sent() {
    let mut plant = spawn(&model_plant("--range 26,29 --rate 100"));
    plant.reset(Some(U0)).unwrap();
    assert_eq!(
        plant.clamp_input(40.0),
        28.5,
        "rate: 100/s × 0.01 s from 27.5"
    );
    assert_eq!(plant.clamp_input(-5.0), 26.5);
    use softpid::plant::Plant;
    plant.advance(40.0, 0.01).unwrap();
    assert_eq!(plant.clamped(), 1);
    assert_eq!(
        plant.clamp_input(40.0),
        29.0,
        "range after one step at 28.5"
    );
}

/// python3 with pybullet and numpy, or `None` after saying why (a failure under CI).
fn pybullet() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import pybullet, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    common::tool_present_or_skip(
        ok,
        "python3 with pybullet 3.2.7",
        "the PyBullet adapter was not run (python3 -m pip install pybullet==3.2.7 numpy)",
    )
}

fn pybullet_plant() -> String {
    format!(
        "exec:python3 {}",
        common::root()
            .join("examples/plants/pybullet_finger.py")
            .display()
    )
}

#[test]
fn the_pybullet_adapter_replays_the_reference_prbs_record_to_its_digits() {
    if !pybullet() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let reference = common::reference("finger/prbs_seed1.csv");
    let plant = pybullet_plant();
    let (o, _) = softpid(
        &[
            "experiment",
            "--plant",
            &plant,
            "--input-from",
            reference.to_str().unwrap(),
            "--held-before",
            "--warmup",
            "2.5",
            "--out",
            "pb.csv",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let d = read_csv(&dir.path().join("pb.csv"), &ReadOptions::default()).unwrap();
    let r = read_csv(
        &reference,
        &ReadOptions {
            held_before: true,
            ..ReadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(d.len(), r.len());
    let fit = common::fit_percent(&r.y, &d.y);
    assert!(fit >= 99.9, "NRMSE fit {fit} %");
    let worst =
        d.y.iter()
            .zip(&r.y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
    assert!(
        worst < 1e-8,
        "largest difference {worst:e} cm (the file has 10 digits)"
    );
    assert!(d.meta.plant.unwrap().starts_with("pybullet-somo-finger"));
}

#[test]
fn the_example_sessions_controller_qualifies_on_pybullet_with_the_contact_and_every_step() {
    if !pybullet() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // At the adapter's range 0–40 (the finger TOML's): the step from the ramp's top, which up
    // would need u ≈ 42.7, is laid down on the plant as on the twin.
    let plant = pybullet_plant();
    let o = qualify_example(&plant, &["--json"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let nominal = &doc["plants"][0];
    assert_eq!(nominal["case"]["name"], "nominal", "{doc}");
    let r = &nominal["plant"]["Ok"];
    let m = &r["thesis"];
    assert_eq!(m["stable"], true, "{m}");
    let rmse = m["after_first_flip"]["rmse"].as_f64().unwrap();
    assert!(rmse < 0.002, "ramp RMSE after the first flip {rmse} cm");
    let hold = &m["hold"];
    let two_a = 2.0 * hold["amp_y"].as_f64().unwrap();
    assert!(two_a <= 0.005, "hold 2A {two_a} cm");
    for step in [&m["step"], &r["step_down"], &r["step_top"]] {
        assert_eq!(step["ok"], true, "{step}");
    }
    let contact = &r["contact"];
    assert_eq!(contact["ok"], true, "{contact}");
    assert!(contact["max_error_after"].as_f64().unwrap() <= 0.005);
    assert_eq!(doc["all_pass"], true, "{doc}");
    assert_eq!(doc["verdicts_agree"], true, "{doc}");
    assert_eq!(r["plan"]["top"]["kind"], "flipped", "{}", r["plan"]);
    assert_eq!(nominal["input_range"], serde_json::json!([0.0, 40.0]));
}

#[test]
fn the_example_controller_passes_every_check_on_the_served_finger_at_its_range() {
    // `softpid plant` serves the built-in finger and declares its range 0–40: the shipped
    // controller (limits 0–40, back-calculation) passes every check there and on the twin.
    let dir = tempfile::tempdir().unwrap();
    let o = qualify_example(&format!("exec:{BIN} plant"), &["--json"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["all_pass"], true, "{doc}");
    assert_eq!(doc["verdicts_agree"], true, "{doc}");
    let row = &doc["plants"][0];
    assert_eq!(row["input_range"], serde_json::json!([0.0, 40.0]));
    for who in ["plant", "twin"] {
        let r = &row[who]["Ok"];
        for step in [&r["thesis"]["step"], &r["step_down"], &r["step_top"]] {
            assert_eq!(step["ok"], true, "{who}: {step}");
            assert_eq!(step["saturated_s"], 0.0, "{who}: {step}");
        }
        assert_eq!(r["thesis"]["main"]["saturated_s"], 0.0, "{who}");
        assert_eq!(r["contact"]["ok"], true, "{who}");
        // The +0.25 cm step from the ramp's top would need u ≈ 42.7: laid down to −0.25 cm.
        let top = &r["plan"]["top"];
        assert_eq!(top["kind"], "flipped", "{top}");
        assert_eq!(top["height"], -0.25, "{top}");
        let needs = top["needs_u"].as_f64().unwrap();
        assert!((needs - 42.7).abs() < 0.2, "{needs}");
    }
    assert_eq!(
        row["plant"], row["twin"],
        "the served finger is the twin, bit for bit"
    );
}

/// The example session's controller and finger.
fn example_controller() -> (Pid, softpid::sim::FingerSetup) {
    let path = common::root().join("sessions/example.json");
    let (s, _) = softpid::session::store::load(&path).unwrap();
    let pid = Pid::new(s.controller.result.as_ref().unwrap().pid.clone()).unwrap();
    (pid, softpid::session::pipeline::finger_setup(&s))
}

#[test]
fn the_qualification_over_the_protocol_on_the_served_finger_equals_the_in_process_one() {
    use softpid::external::check::qualify_on_plants;
    use softpid::sim::qualify::{case_setup, qualification_set, run_plant, select_cases};
    let (pid, twin) = example_controller();
    let cases = select_cases(&qualification_set(&twin), "friction-2,seed-1,u0-20").unwrap();
    assert_eq!(cases.len(), 3);
    // A declared range that never binds, so the twin is the session's finger as qualified.
    let cmd = PlantCommand::parse(&format!("exec:{BIN} plant --range -1000,1000")).unwrap();
    let rows = qualify_on_plants(
        &cmd,
        &ExternalOptions::default(),
        &twin,
        &pid,
        &cases,
        &|_, _, _| {},
        &|| false,
    );
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[0].case.name, "nominal");
    for (row, case) in rows
        .iter()
        .zip(std::iter::once(softpid::sim::qualify::PlantCase::nominal()).chain(cases.clone()))
    {
        // The case's overrides reached the plant process as --set words.
        for (k, _) in &case.overrides {
            assert!(
                row.command.contains(&format!("{k}=")) && row.command.contains("--set"),
                "{}",
                row.command
            );
        }
        let plant = row.plant.as_ref().unwrap();
        let in_process = run_plant(&case_setup(&twin, &case).unwrap(), &pid).unwrap();
        assert_eq!(row.twin.as_ref().unwrap(), &in_process, "{}", case.name);
        if case.noisy {
            // A plant process's rest ΔR (where the reference starts) is its first, noisy,
            // sample; in process it is the noise-free rest: the runs differ by that offset.
            let (a, b) = (
                plant.thesis.after_first_flip.rmse,
                in_process.thesis.after_first_flip.rmse,
            );
            assert!((a - b).abs() <= 0.02 * b, "{}: {a} vs {b}", case.name);
        } else {
            assert_eq!(
                plant, &in_process,
                "{}: plant process vs in process",
                case.name
            );
        }
        assert!(row.verdicts_agree());
        // The contact's open-loop size, measured on the process and on the twin: equal
        // (noise-free), near the 0.1 cm opening of the frictionless statics it is sized on.
        let (moved, twin_moved) = (
            row.contact_open_loop.unwrap(),
            row.twin_contact_open_loop.unwrap(),
        );
        if !case.noisy {
            assert_eq!(moved, twin_moved, "{}", case.name);
        }
        assert!(
            (-0.12..-0.08).contains(&twin_moved),
            "{}: {twin_moved}",
            case.name
        );
        // The contact ran on the process: it needs the tip force sent in the step.
        assert!(plant.contact.unwrap().force.abs() > 0.0, "{}", case.name);
    }
    assert!(
        rows.iter().all(|r| r.passes()),
        "the example controller passes"
    );
}

#[test]
fn a_plant_without_a_tip_force_cannot_run_the_contact_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let o = qualify_example(&model_plant(""), &[], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("takes no tip force") && e.contains("nominal"),
        "{e}"
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("could not run"), "{out}");
}

#[test]
fn qualify_flags_are_checked_before_any_plant_starts() {
    let dir = tempfile::tempdir().unwrap();
    let session = common::root().join("sessions/example.json");
    let s = session.to_str().unwrap();
    let (o, _) = softpid(&["simulate", "--session", s, "--qualify"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--qualify runs the robust qualification on an external plant"));
    let o = qualify_example(&model_plant(""), &["--cases", "frictoin"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("no plant case matches `frictoin`")
            && e.contains("friction-0.5")
            && e.contains("u0-20"),
        "{e}"
    );
}

#[test]
fn run_with_the_served_finger_as_plant_recommends_the_finger_runs_controller_and_qualifies_it_there()
 {
    let dir = tempfile::tempdir().unwrap();
    let plant = format!("exec:{BIN} plant --range=-1000,1000");
    let (o, _) = softpid(
        &[
            "run",
            "--plant",
            &plant,
            // The nominal finger as the twin: the same finger as the default run's.
            "--no-calibrate",
            "--cases",
            "u0-20",
            "--session-out",
            "s.json",
            "--json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The served finger is the built-in finger: the same data, so the same controller as the
    // default run on the finger (the example session is that run).
    let (example, _) =
        softpid::session::store::load(&common::root().join("sessions/example.json")).unwrap();
    let adopted = example.verification.adopted.as_ref().unwrap();
    assert_eq!(
        doc["adopted"]["name"],
        adopted.name.as_str(),
        "{}",
        doc["adopted"]
    );
    let on = &doc["on_plant"];
    assert_eq!(on["all_pass"], true, "{on}");
    assert_eq!(
        on["plants"].as_array().unwrap().len(),
        2,
        "nominal and u₀ = 20"
    );
    let (s, _) = softpid::session::store::load(&dir.path().join("s.json")).unwrap();
    assert_eq!(
        s.controller.result.as_ref().unwrap().pid,
        example.controller.result.as_ref().unwrap().pid
    );
    assert!(matches!(
        s.experiment.source,
        softpid::session::DataSource::External { .. }
    ));
    assert_eq!(
        s.experiment.dataset.as_ref().unwrap().y,
        example.experiment.dataset.as_ref().unwrap().y
    );
    assert_eq!(s.finger.plant.as_deref(), Some(&plant["exec:".len()..]));
    let check = s.verification.on_plant.as_ref().unwrap();
    assert_eq!(check.controller, adopted.name);
    assert!(check.all_pass());
}

#[test]
fn run_refuses_a_plant_that_is_not_exec_and_a_bad_case_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (o, t) = softpid(&["run", "--plant", "finger"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--plant finger: give exec:"),
        "{}",
        stderr(&o)
    );
    let plant = format!("exec:{BIN} plant");
    let (o, _) = softpid(
        &["run", "--plant", &plant, "--cases", "gravity"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no plant case matches `gravity`"),
        "{}",
        stderr(&o)
    );
    assert!(t < Duration::from_secs(5), "refused at once");
}
