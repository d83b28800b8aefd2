//! Terminal UI benches: frame render time of the heaviest screens (Tune: root locus with its
//! ζ/ωn grid, branches, charts; Simulate: three live charts with the baseline, the moving
//! finger, the metrics table; Validate: pole-zero map, Bode, correlations) on ratatui's
//! `TestBackend` at 100×30, and the key-press → updated state time of a gain change (one
//! `Action::Adjust` on kp: PID, loop analysis with exact margins and Ms, root locus of 160
//! gains, 5 s step and 30 s ramp responses). Targets: < 5 ms per frame, < 2 ms per key.
//!
//! The state is the default scenario walked headlessly: thesis PRBS experiment, ARMAX order
//! table 1–4 (2 trials), the recommended model, Ziegler–Nichols PID with the extra
//! integrator.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use softpid::app::{Action, App, FieldId, Step};

fn select(a: &mut App, id: FieldId) {
    let i = a
        .fields(a.step)
        .iter()
        .position(|f| f.id == id)
        .expect("field");
    a.apply(Action::Select(i));
}

fn walked() -> App {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut a = App::with_assets(root.join("assets/fingers"), PathBuf::from("no-such-dir"));
    a.autosave_enabled = false;
    a.apply(Action::GoTo(Step::Experiment));
    select(&mut a, FieldId::RUN_EXPERIMENT);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    a.apply(Action::GoTo(Step::Identify));
    a.apply(Action::SetField(FieldId::MAX_ORDER, "4".into()));
    a.apply(Action::SetField(FieldId::TRIALS, "2".into()));
    select(&mut a, FieldId::RUN_IDENTIFY);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(300)));
    a.apply(Action::GoTo(Step::Tune));
    select(&mut a, FieldId::RULE);
    a.apply(Action::Activate);
    // A finished live run with the baseline shown.
    a.apply(Action::GoTo(Step::Simulate));
    a.apply(Action::CycleSpeed);
    a.apply(Action::CycleSpeed);
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    a.apply(Action::ToggleBaseline);
    a
}

fn benches(c: &mut Criterion) {
    let mut a = walked();
    let mut term = Terminal::new(TestBackend::new(100, 30)).expect("terminal");
    for step in [Step::Tune, Step::Simulate, Step::Validate, Step::Experiment] {
        a.apply(Action::GoTo(step));
        let name = format!("frame_{}_100x30", step.title().to_lowercase());
        c.bench_function(&name, |b| {
            b.iter(|| {
                term.draw(|f| f.render_widget(&a, f.area())).expect("draw");
                black_box(term.backend().buffer().area);
            })
        });
    }
    a.apply(Action::GoTo(Step::Tune));
    select(&mut a, FieldId::KP);
    let mut dir = 1;
    c.bench_function("key_gain_change_tune", |b| {
        b.iter(|| {
            // Alternate up and down so the gains stay near the design.
            a.apply(Action::Adjust { dir, coarse: false });
            dir = -dir;
            black_box(a.tune_view.as_ref().map(|v| v.ramp_rmse));
        })
    });
}

criterion_group! {
    name = tui;
    config = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = benches
}
criterion_main!(tui);
