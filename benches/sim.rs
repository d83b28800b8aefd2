//! Closed-loop benches (issue 5 targets): a 30 s closed loop on the SoMo finger (target ≥ 1000×
//! real time, i.e. < 30 ms), the 5×5 robustness sweep (stiffness × tip mass, thesis scenario of
//! 50 s each) on the rayon pool and on one thread (their ratio shows both cores at work), the
//! candidate table on the thesis models, `softpid run`'s whole pipeline (target < 5 s), and the
//! Tune screen's plant preview (30 s ramp + 10 s hold on the default finger with the controller
//! of `sessions/example.json`, the default session with every step run: target ≤ 50 ms).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use softpid::control::{Pid, PidConfig};
use softpid::ident::Model;
use softpid::plant::FingerDef;
use softpid::sim::candidates::{
    CandidateModels, NamedModel, default_candidates, evaluate_candidates, zn_pid_extra,
};
use softpid::sim::sweep::grid_5x5;
use softpid::sim::{FingerSetup, LoopOptions, Reference, run_loop, sweep};

#[path = "../tests/common/mod.rs"]
mod common;

/// A reference model of `tests/data/reference/closedloop` (located by `tests/common`).
fn model(name: &str) -> Model {
    common::closedloop_model(name)
}

fn benches(c: &mut Criterion) {
    let setup = FingerSetup::new(FingerDef::default_finger());
    let m = model("armax2");
    let g = zn_pid_extra(&m, "ARMAX(2)").expect("zn");
    let pid = Pid::new(PidConfig {
        dead_band: 0.002,
        ..PidConfig::thesis(g.kp, g.ki, g.kd, 0.01)
    })
    .expect("pid");
    let y0 = setup.rest_delta_r().expect("rest");
    let ramp = Reference::thesis_ramp(y0).samples(0.01);
    let opts: LoopOptions = setup.loop_options(&pid);

    let mut grp = c.benchmark_group("sim");
    grp.sample_size(20);
    // The Tune screen's plant preview: one run per edit of the controller, target ≤ 50 ms.
    let example = softpid::session::Session::load(common::root().join("sessions/example.json"))
        .expect("sessions/example.json")
        .0;
    let preview_setup = softpid::session::pipeline::finger_setup(&example);
    let preview_pid = Pid::new(
        example
            .controller
            .result
            .as_ref()
            .expect("the example's controller")
            .pid
            .clone(),
    )
    .expect("pid");
    grp.bench_function("tune_plant_preview", |b| {
        b.iter(|| black_box(preview_setup.plant_preview(&preview_pid).expect("preview")))
    });
    grp.bench_function("closed_loop_30s_finger", |b| {
        b.iter(|| {
            let f = setup.at_rest().expect("finger");
            black_box(run_loop(f, pid.clone(), ramp.clone(), opts).expect("run"))
        })
    });
    grp.sample_size(10);
    grp.measurement_time(Duration::from_secs(20));
    let sc = setup.thesis_scenario().expect("scenario");
    let vars = grid_5x5(&setup);
    grp.bench_function("sweep_5x5_parallel", |b| {
        b.iter(|| black_box(sweep(&setup, &pid, &sc, &vars, &|_, _| {}, &|| false).expect("sweep")))
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    grp.bench_function("sweep_5x5_one_thread", |b| {
        b.iter(|| {
            one.install(|| {
                black_box(sweep(&setup, &pid, &sc, &vars, &|_, _| {}, &|| false).expect("sweep"))
            })
        })
    });
    let models = CandidateModels {
        recommended: NamedModel {
            name: "ARMAX(2)".into(),
            model: m.clone(),
        },
        neighbours: vec![NamedModel {
            name: "ARMAX(3)".into(),
            model: model("armax3"),
        }],
        baseline: Some(NamedModel {
            name: "ARX(2,2)".into(),
            model: model("arx2"),
        }),
    };
    grp.bench_function("candidates_thesis_models", |b| {
        b.iter(|| {
            let (cands, _) = default_candidates(&models, None, None);
            black_box(evaluate_candidates(&setup, &models, &cands, &sc, &|_, _| {}).expect("eval"))
        })
    });
    // The whole `softpid run` (the session's steps with the plant verification and its robust
    // qualification): target ≤ 5 s.
    grp.bench_function("run_session_default", |b| {
        b.iter(|| {
            let mut s = softpid::session::Session::default_scenario();
            softpid::session::pipeline::run_all(&mut s).expect("pipeline");
            black_box(s)
        })
    });
    // `softpid run --tune-on-plant`: target ≤ 20 s.
    grp.measurement_time(Duration::from_secs(170));
    grp.bench_function("run_session_tune_on_plant", |b| {
        b.iter(|| {
            let mut s = softpid::session::Session::default_scenario();
            s.simulation.settings.tune_on_plant = true;
            softpid::session::pipeline::run_all(&mut s).expect("pipeline");
            black_box(s)
        })
    });
    // Calibration of the twin (`softpid calibrate`) on the E1 finger (stiffness 200,
    // friction 0.5, lag 0.04 s), the calibration experiment recorded on it: target ≤ 20 s.
    let mut e1 = softpid::plant::FingerDef::default_finger();
    for (k, v) in [
        ("joints.stiffness", "200"),
        ("joints.friction", "0.5"),
        ("actuation.lag", "0.04"),
    ] {
        e1.set(k, v).expect("E1");
    }
    let input = softpid::sim::calibrate::calibration_input((0.0, 40.0), 27.5, 0.01, 1)
        .expect("calibration input");
    let data = softpid::experiment::play(
        &mut softpid::plant::Finger::new(&e1, &softpid::plant::SimSettings::default())
            .expect("E1 finger"),
        &input.u,
        0.01,
        input.warmup,
        softpid::experiment::DatasetMeta::default(),
        &mut |_, _| {},
    )
    .expect("E1 data");
    grp.measurement_time(Duration::from_secs(120));
    grp.bench_function("calibrate_e1", |b| {
        b.iter(|| {
            black_box(
                softpid::sim::calibrate::calibrate(
                    &softpid::plant::FingerDef::default_finger(),
                    std::slice::from_ref(&data),
                    &softpid::sim::calibrate::CalibrationOptions::default(),
                )
                .expect("calibration"),
            )
        })
    });
    grp.finish();
}

criterion_group!(sim, benches);
criterion_main!(sim);
