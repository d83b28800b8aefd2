//! One verified controller through every face: the controller `softpid run` recommends is the
//! one its saved session, its report and its C file carry (the C compiled and run against the
//! Rust `Pid`); one model and one set of controller settings give bit-identical gains and
//! margins through `softpid tune --json`, the app's Tune state, the session, the report and
//! the C file; when no candidate qualifies the session, report and C say NOT VERIFIED and
//! why; a schema-1 session migrates and reopens; `simulate --session` runs the adopted
//! controller; the user's own Tune controller is judged by the same rules as the candidates.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value;
use softpid::control::{Pid, PidConfig};
use softpid::session::{AdoptionKind, Session, pipeline};
use softpid::sim::candidates::USER_CANDIDATE;

/// One `softpid run --json --session-out s.json --report r`, shared by the tests.
struct RunOut {
    dir: PathBuf,
    json: Value,
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_softpid")
}

fn run_out() -> &'static RunOut {
    static R: OnceLock<RunOut> = OnceLock::new();
    R.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let o = Command::new(bin())
            .args(["run", "--json", "--session-out", "s.json", "--report", "r"])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // The exact reader: every float correctly rounded, so equality below is bitwise.
        let json = softpid::session::json::parse(&String::from_utf8(o.stdout).unwrap()).unwrap();
        RunOut { dir, json }
    })
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The `#define NAME value` of a C file, parsed exactly.
fn c_define(c: &str, name: &str) -> f64 {
    let line = c
        .lines()
        .find(|l| l.starts_with(&format!("#define {name} ")))
        .unwrap_or_else(|| panic!("no {name} in the C file"));
    line.split_whitespace().nth(2).unwrap().parse().unwrap()
}

/// Compile `c_file` with a harness and check its output against the Rust `Pid` of `cfg` on a
/// ramp-like test signal (relative 1e-12); false when no compiler (outside CI).
fn c_matches_rust(c_file: &Path, cfg: &PidConfig) -> bool {
    let cc = Command::new("cc").arg("--version").output().is_ok();
    if !common::tool_present_or_skip(cc, "the C compiler `cc`", "the exported C was not run") {
        return false;
    }
    let dir = tempfile::tempdir().unwrap();
    let exe = common::compile_controller(dir.path(), &std::fs::read_to_string(c_file).unwrap());
    let mut y = 0.0;
    let sig: Vec<(f64, f64)> = (0..2000)
        .map(|k| {
            let t = k as f64 * 0.01;
            let r = 0.1 * (t % 10.0 - 5.0).abs();
            y += 0.05 * (r - y) + 0.0004 * ((k * 7919 % 101) as f64 / 101.0 - 0.5);
            (r, y)
        })
        .collect();
    let c_u = common::run_controller(&exe, None, &sig);
    assert_eq!(c_u.len(), sig.len());
    let mut pid = Pid::new(cfg.clone()).unwrap();
    for (k, ((r, y), cu)) in sig.iter().zip(&c_u).enumerate() {
        let u = pid.step(*r, *y);
        assert!(
            (u - cu).abs() <= 1e-12 * u.abs().max(1.0),
            "sample {k}: Rust u = {u}, C u = {cu}"
        );
    }
    true
}

#[test]
fn run_session_report_and_c_carry_the_recommended_candidate() {
    let r = run_out();
    let name = r.json["recommended"]
        .as_str()
        .expect("a candidate qualifies on the default finger");
    let cand = r.json["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap();
    let (kp, ki, kd) = (
        f(&cand["gains"]["kp"]),
        f(&cand["gains"]["ki"]),
        f(&cand["gains"]["kd"]),
    );
    let dead_band = f(&cand["dead_band"]);
    assert_eq!(r.json["adopted"]["kind"], "recommended");
    assert_eq!(r.json["adopted"]["name"], name);

    // The session.
    let (s, _) = Session::load(r.dir.join("s.json")).unwrap();
    let pid = s.controller.result.as_ref().unwrap().pid.clone();
    assert_eq!(
        (pid.kp, pid.ki, pid.kd, pid.dead_band),
        (kp, ki, kd, dead_band)
    );
    assert_eq!(
        serde_json::to_value(pid.derivative).unwrap(),
        cand["derivative"]
    );
    assert_eq!(
        pid.extra_integrator,
        cand["extra_integrator"].as_bool().unwrap()
    );
    let a = s.verification.adopted.as_ref().unwrap();
    assert_eq!(
        (a.kind, a.name.as_str(), a.verified),
        (AdoptionKind::Recommended, name, true)
    );

    // The report: the selection names it with its exact gains; the closed-loop table of the
    // controller it simulated shows no hunting and the step survived.
    let md = std::fs::read_to_string(r.dir.join("r/report.md")).unwrap();
    assert!(
        md.contains("## Controller selection"),
        "no selection section"
    );
    assert!(md.contains(&format!(
        "Chosen controller: {name} (recommended: it qualifies on the plant"
    )));
    assert!(md.contains(&format!(
        "Gains kp = {kp}, ki = {ki}, kd = {kd} (exact), dead-band {dead_band} cm"
    )));
    assert!(
        md.contains(&format!("| kp | {kp} |")),
        "the controller table's kp"
    );
    let row = md
        .lines()
        .find(|l| l.starts_with("| controller |"))
        .expect("the closed-loop table's controller row");
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    // | controller | stable | … | hold ptp | hunting | step ok |
    assert_eq!(cells[2], "yes", "stable: {row}");
    assert_eq!(cells[cells.len() - 3], "no", "hunting: {row}");
    assert_eq!(cells[cells.len() - 2], "yes", "step ok: {row}");

    // The C file: the same numbers, and it computes what the Rust Pid computes.
    let c_path = r.dir.join("r/softpid_controller.c");
    let c = std::fs::read_to_string(&c_path).unwrap();
    assert_eq!(c_define(&c, "SOFTPID_KP"), kp);
    assert_eq!(c_define(&c, "SOFTPID_KI"), ki);
    assert_eq!(c_define(&c, "SOFTPID_KD"), kd);
    if dead_band > 0.0 {
        assert_eq!(c_define(&c, "SOFTPID_DEAD_BAND"), dead_band);
    }
    assert!(!c.contains("NOT VERIFIED"));
    c_matches_rust(&c_path, &pid);
}

#[test]
fn simulate_session_runs_the_adopted_controller() {
    let r = run_out();
    let o = Command::new(bin())
        .args(["simulate", "--session", "s.json", "--json"])
        .current_dir(&r.dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = softpid::session::json::parse(&String::from_utf8(o.stdout).unwrap()).unwrap();
    let (s, _) = Session::load(r.dir.join("s.json")).unwrap();
    let pid = s.controller.result.unwrap().pid;
    assert_eq!(f(&d["gains"]["kp"]), pid.kp);
    assert_eq!(f(&d["gains"]["ki"]), pid.ki);
    assert_eq!(f(&d["gains"]["kd"]), pid.kd);
    assert_eq!(f(&d["dead_band"]), pid.dead_band);
    assert_eq!(d["metrics"]["hunting"], false);
}

#[test]
fn the_users_tune_controller_is_judged_by_the_same_rules_as_the_candidates() {
    let r = run_out();
    let (s, _) = Session::load(r.dir.join("s.json")).unwrap();
    let v = s.verification.result.unwrap();
    let user = v.candidates.last().unwrap();
    assert_eq!(user.candidate.name, USER_CANDIDATE);
    // `run` tunes Ziegler–Nichols PID + extra integrator on the recommended model first: the
    // same controller as the thesis row, so the same run, the same figures, the same verdict.
    let zn = v.thesis_zn().unwrap();
    assert_eq!(user.candidate.config, zn.candidate.config);
    assert_eq!(user.metrics, zn.metrics);
    assert_eq!(user.model_loop_stable, zn.model_loop_stable);
    assert_eq!(user.qualifies(), zn.qualifies());
    assert_eq!(user.verdict(), zn.verdict());
    // The thesis design hunts on the finger (it is the row a user compares against).
    assert!(zn.metrics.hunting() && !zn.qualifies());
    assert!(
        zn.verdict().text().starts_with("hunts at "),
        "{}",
        zn.verdict().text()
    );
}

#[test]
fn when_no_candidate_qualifies_session_report_and_c_say_not_verified() {
    let r = run_out();
    let (mut s, _) = Session::load(r.dir.join("s.json")).unwrap();
    // Every candidate hunts: none qualifies.
    let v = s.verification.result.as_mut().unwrap();
    for c in &mut v.candidates {
        if let Some(h) = &mut c.metrics.hold {
            h.hunting = true;
            h.amp_y = 0.05;
        }
    }
    v.recommended = softpid::sim::recommend(&v.candidates);
    assert_eq!(v.recommended, None);
    // The tuned design of the Tune step, as before the verification.
    pipeline::tune(&mut s).unwrap();
    s.controller.settings = softpid::session::ControllerSettings::default();
    pipeline::tune(&mut s).unwrap();
    pipeline::adopt(&mut s, None).unwrap();
    let a = s.verification.adopted.clone().unwrap();
    assert_eq!(a.kind, AdoptionKind::NoneQualified);
    assert!(!a.verified && a.candidate.is_none());
    assert!(
        a.verdict.contains("no candidate qualifies"),
        "{}",
        a.verdict
    );
    let dir = tempfile::tempdir().unwrap();
    s.save(dir.path().join("nq.json")).unwrap();
    let (back, _) = Session::load(dir.path().join("nq.json")).unwrap();
    assert_eq!(back.verification.adopted, Some(a));
    let w = softpid::report::write_report(&back, &dir.path().join("rep")).unwrap();
    let md = std::fs::read_to_string(&w.markdown).unwrap();
    assert!(
        md.contains("none qualified: the tuned design is kept, NOT VERIFIED"),
        "report"
    );
    let c = std::fs::read_to_string(dir.path().join("rep/softpid_controller.c")).unwrap();
    assert!(
        c.starts_with("/* NOT VERIFIED on the plant: no candidate qualifies"),
        "C header"
    );
}

#[test]
fn a_schema_1_session_migrates_to_the_current_schema_and_reopens() {
    let r = run_out();
    let text = std::fs::read_to_string(r.dir.join("s.json")).unwrap();
    let mut doc = softpid::session::json::parse(&text).unwrap();
    let o = doc.as_object_mut().unwrap();
    o.remove("verification");
    o.insert("schema_version".into(), Value::from(1));
    let v1 = serde_json::to_string(&doc).unwrap();
    let (s, warnings) = Session::from_json_str(&v1, "v1.json").unwrap();
    assert_eq!(s.schema_version, softpid::session::SCHEMA_VERSION);
    assert_eq!(s.verification, Default::default());
    assert!(
        warnings
            .iter()
            .any(|w| w.path == "verification" && w.message.contains("not verified")),
        "{warnings:?}"
    );
    // It saves as the current version and opens again, the controller unchanged.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("migrated.json");
    s.save(&p).unwrap();
    let (back, w2) = Session::load(&p).unwrap();
    assert!(w2.is_empty(), "{w2:?}");
    assert_eq!(back.controller, s.controller);
    assert!(
        std::fs::read_to_string(&p)
            .unwrap()
            .contains("\"schema_version\": 3")
    );
}

#[test]
fn one_model_and_settings_give_bit_identical_gains_and_margins_through_every_face() {
    let model_path = &common::closedloop("armax2").display().to_string();
    let model: softpid::ident::Model = common::closedloop_model("armax2");
    // 1. softpid tune --json (ZN PID + extra integrator: the default controller settings).
    let o = Command::new(bin())
        .args([
            "tune",
            "--model",
            model_path,
            "--extra-integrator",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = softpid::session::json::parse(&String::from_utf8(o.stdout).unwrap()).unwrap();
    let cli = [
        f(&t["gains"]["kp"]),
        f(&t["gains"]["ki"]),
        f(&t["gains"]["kd"]),
        f(&t["margins"]["gm"]),
        f(&t["margins"]["pm"]),
        f(&t["margins"]["ms"]),
    ];
    // 2. The app's Tune state on the same model.
    let tmp = tempfile::tempdir().unwrap();
    let mut app = softpid::app::App::with_assets(tmp.path().join("f"), tmp.path().join("s"));
    app.autosave_enabled = false;
    app.apply(softpid::app::Action::UseModel(Box::new(model.clone())));
    let an = app.tune_view.as_ref().unwrap().analysis.clone().unwrap();
    let c = &app.tune.cfg;
    let in_app = [
        c.kp,
        c.ki,
        c.kd,
        an.margins.gm.unwrap(),
        an.margins.pm.unwrap(),
        an.margins.ms.unwrap(),
    ];
    assert_eq!(in_app, cli, "app vs softpid tune");
    // 3. The session pipeline (and what the app stored in its session).
    let mut s = Session::default_scenario();
    s.identification.model = Some(model);
    pipeline::tune(&mut s).unwrap();
    let r = s.controller.result.clone().unwrap();
    let session = [
        r.pid.kp,
        r.pid.ki,
        r.pid.kd,
        r.margins.gm.unwrap(),
        r.margins.pm.unwrap(),
        r.margins.ms.unwrap(),
    ];
    assert_eq!(session, cli, "session vs softpid tune");
    assert_eq!(
        app.session.controller.result,
        Some(r.clone()),
        "app's session"
    );
    // 4. The report and 5. the C file.
    let w = softpid::report::write_report(&s, &tmp.path().join("rep")).unwrap();
    let md = std::fs::read_to_string(&w.markdown).unwrap();
    for (label, v) in [("kp", cli[0]), ("ki (1/s)", cli[1]), ("kd (s)", cli[2])] {
        assert!(md.contains(&format!("| {label} | {v} |")), "report {label}");
    }
    let c = std::fs::read_to_string(tmp.path().join("rep/softpid_controller.c")).unwrap();
    assert_eq!(
        [
            c_define(&c, "SOFTPID_KP"),
            c_define(&c, "SOFTPID_KI"),
            c_define(&c, "SOFTPID_KD")
        ],
        [cli[0], cli[1], cli[2]]
    );
}

#[test]
fn a_diverged_candidates_non_finite_figures_are_stored_as_finite_numbers() {
    // A run that blew up can leave ±∞ or NaN in its integrals; the session stores only finite
    // numbers, so the verification's sanitiser maps them to ±DIVERGED_FIGURE and the file
    // saves and loads again.
    use softpid::session::finite::{DIVERGED_FIGURE, check, sanitise_metrics};
    let r = run_out();
    let (s, _) = Session::load(r.dir.join("s.json")).unwrap();
    let mut m = s.verification.result.unwrap().candidates[0].metrics.clone();
    m.main.rmse = f64::INFINITY;
    m.main.iae = f64::NEG_INFINITY;
    m.after_first_flip.ise = f64::NAN;
    m.diverged_at = Some(f64::NAN);
    if let Some(h) = &mut m.hold {
        h.ptp_y = f64::INFINITY;
    }
    assert!(check(&m).is_err());
    sanitise_metrics(&mut m);
    check(&m).unwrap();
    assert_eq!(m.main.rmse, DIVERGED_FIGURE);
    assert_eq!(m.main.iae, -DIVERGED_FIGURE);
    assert_eq!(m.after_first_flip.ise, DIVERGED_FIGURE);
    assert_eq!(m.diverged_at, Some(DIVERGED_FIGURE));
}
