//! The Finger step's `plant` field: the experiment and the live simulation run on an external
//! plant process (docs/architecture.md §3.11), here `softpid plant` serving the built-in finger,
//! so every number can be checked against the in-process run. A plant that fails keeps the rows
//! recorded so far (marked partial); Esc cancels a live run on the plant at the next sample.
#![allow(clippy::unwrap_used)]

mod common;

use common::{select, type_into};
use std::path::Path;
use std::time::{Duration, Instant};

use softpid::app::{Action, App, FieldId, Step};
use softpid::session::{DataSource, Session};

const BIN: &str = env!("CARGO_BIN_EXE_softpid");

/// Choose the external plant `cmd` on the Finger step, as a user does: Enter on `plant`, then
/// the command in the prompt.
fn choose_plant(a: &mut App, cmd: &str) {
    a.apply(Action::GoTo(Step::Finger));
    select(a, FieldId::PLANT);
    a.apply(Action::Activate);
    assert!(a.prompt.is_some(), "Enter on `plant` asks for the command");
    type_into(a, cmd);
    let f = a
        .fields(Step::Finger)
        .into_iter()
        .find(|f| f.id == FieldId::PLANT)
        .unwrap();
    assert!(f.value.starts_with("external: "), "{}", f.value);
}

fn example_app(dir: &Path) -> App {
    let (s, _) = Session::load(common::root().join("sessions/example.json")).unwrap();
    let mut a = App::with_session(
        s,
        None,
        common::root().join("assets/fingers"),
        dir.join("sessions"),
    );
    a.autosave_enabled = false;
    a
}

#[test]
fn the_experiment_runs_on_the_chosen_plant_and_the_session_names_it() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = example_app(tmp.path());
    let local = a.session.experiment.dataset.clone().unwrap();
    choose_plant(&mut a, &format!("{BIN} plant"));
    assert!(a.session.identification.model.is_some(), "the model stays");
    a.apply(Action::GoTo(Step::Experiment));
    select(&mut a, FieldId::RUN_EXPERIMENT);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(60)), "{:?}", a.status);
    let d = a.session.experiment.dataset.clone().unwrap();
    assert_eq!(d.y, local.y, "the served finger is the built-in finger");
    let plant = d.meta.plant.clone().unwrap();
    assert!(
        plant.starts_with("softpid finger somo-finger (exec:"),
        "{plant}"
    );
    assert_eq!(
        a.session.experiment.source,
        DataSource::External {
            plant: plant.clone()
        }
    );
    // The session saves and reopens with the plant and the provenance.
    let path = tmp.path().join("ext.json");
    a.session.save(&path).unwrap();
    let (back, _) = Session::load(&path).unwrap();
    assert_eq!(back.finger.plant, a.session.finger.plant);
    assert_eq!(back.experiment.source, DataSource::External { plant });
}

#[test]
fn a_plant_that_fails_mid_experiment_leaves_the_rows_so_far_marked_partial() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = example_app(tmp.path());
    choose_plant(&mut a, &format!("{BIN} plant --fault exit@100"));
    a.apply(Action::GoTo(Step::Experiment));
    select(&mut a, FieldId::RUN_EXPERIMENT);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    let d = a.session.experiment.dataset.clone().unwrap();
    assert_eq!(d.len(), 101);
    let why = d.meta.partial.clone().unwrap();
    assert!(
        why.contains("at sample 101") && why.contains("the process exited"),
        "{why}"
    );
    assert!(a.status.text.contains("(partial)"), "{}", a.status.text);
}

#[test]
fn the_live_simulation_on_the_chosen_plant_equals_the_finger_run_and_records_the_plant() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = example_app(tmp.path());
    let on_finger = a.session.simulation.result.clone().unwrap();
    choose_plant(&mut a, &format!("{BIN} plant"));
    a.apply(Action::GoTo(Step::Simulate));
    select(&mut a, FieldId::SIM_SPEED);
    a.apply(Action::SetField(FieldId::SIM_SPEED, "max".into()));
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(120)), "{:?}", a.status);
    let r = a.session.simulation.result.clone().unwrap();
    assert!(
        r.plant.as_deref().unwrap().starts_with("softpid finger"),
        "{:?}",
        r.plant
    );
    assert_eq!(r.rest_delta_r, on_finger.rest_delta_r);
    assert_eq!(
        r.controller.trace.samples,
        on_finger.controller.trace.samples
    );
    assert!(r.baseline.is_none(), "no baseline on an external plant");
    assert!(
        a.sim
            .baseline_error
            .as_deref()
            .unwrap()
            .contains("simulated finger")
    );
}

#[test]
fn esc_cancels_a_live_run_on_the_plant_at_the_next_sample() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = example_app(tmp.path());
    // Real time (1×): 40 s of scenario; cancelled after the first samples.
    choose_plant(&mut a, &format!("{BIN} plant"));
    a.apply(Action::GoTo(Step::Simulate));
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    let start = Instant::now();
    while a.sim.samples.is_empty() && start.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
        a.apply(Action::Tick);
    }
    assert!(!a.sim.samples.is_empty() && a.busy());
    a.apply(Action::Cancel);
    let cancelled = Instant::now();
    assert!(a.wait_for_jobs(Duration::from_secs(10)));
    assert!(
        cancelled.elapsed() < Duration::from_secs(5),
        "{:?}",
        cancelled.elapsed()
    );
    assert!(!a.busy());
}

#[test]
fn verify_qualifies_the_adopted_controller_on_the_external_plant_beside_its_twin() {
    use softpid::app::JobKind;
    let tmp = tempfile::tempdir().unwrap();
    let mut a = example_app(tmp.path());
    // On the simulated finger there is nothing external to qualify on: refused, saying why.
    a.apply(Action::GoTo(Step::Verify));
    select(&mut a, FieldId::QUALIFY_ON_PLANT);
    a.apply(Action::Activate);
    assert!(
        a.status.text.contains("choose an external plant in step 1"),
        "{:?}",
        a.status
    );
    // A declared range that never binds: the twin is then the session's finger as qualified.
    choose_plant(&mut a, &format!("{BIN} plant --range=-1000,1000"));
    if a.session.verification.adopted.is_none() {
        a.apply(Action::GoTo(Step::Verify));
        select(&mut a, FieldId::ADOPT_RECOMMENDED);
        a.apply(Action::Activate);
    }
    assert!(a.session.verification.adopted.as_ref().unwrap().verified);
    a.apply(Action::GoTo(Step::Verify));
    select(&mut a, FieldId::QUALIFY_ON_PLANT_CASES);
    a.apply(Action::Activate);
    assert!(a.job(JobKind::PlantQualify).is_some(), "{:?}", a.status);
    assert!(a.wait_for_jobs(Duration::from_secs(300)), "{:?}", a.status);
    let c = a.session.verification.on_plant.clone().expect("the check");
    // 0–40 leaves one other operating point (u₀ = 20): the nominal plant and eight cases.
    assert_eq!(c.rows.len(), 9, "the nominal plant and the eight cases");
    assert_eq!(
        c.controller,
        a.session.verification.adopted.as_ref().unwrap().name
    );
    for r in &c.rows {
        assert!(r.passes(), "{}: {:?}", r.case.name, r.plant);
        assert!(r.verdicts_agree(), "{}", r.case.name);
        if !r.case.noisy {
            // The served finger is the built-in finger: the same runs, bit for bit.
            assert_eq!(r.plant, r.twin, "{}", r.case.name);
        }
    }
    assert!(
        a.status
            .text
            .contains("on the external plant: 9 of 9 plants pass on the plant; the twin's verdict differs on 0"),
        "{:?}",
        a.status
    );
    // Saved and reopened, the check is the session's; the report shows it.
    let path = tmp.path().join("checked.json");
    softpid::session::store::save(&a.session, &path).unwrap();
    let (back, _) = Session::load(&path).unwrap();
    assert_eq!(back.verification.on_plant.as_ref(), Some(&c));
    let md = softpid::report::to_markdown(&softpid::report::render(&back).unwrap());
    assert!(
        md.contains("### On the external plant"),
        "the report's section"
    );
    assert!(md.contains("9 of 9 plants pass on the plant;"));
    assert!(md.contains("u₀ = 20"));
    // Adopting another row drops it: it was about the controller adopted before.
    let other = a
        .session
        .verification
        .result
        .as_ref()
        .unwrap()
        .candidates
        .iter()
        .position(|x| x.qualifies() || x.outranked())
        .filter(|i| Some(*i) != a.session.verification.adopted.as_ref().unwrap().candidate);
    let i = other.expect("another row to adopt");
    let row = a.verify_rows_start() + i;
    a.apply(Action::Select(row));
    a.apply(Action::Activate);
    assert_eq!(
        a.session.verification.adopted.as_ref().unwrap().candidate,
        Some(i)
    );
    assert!(a.session.verification.on_plant.is_none());
}
