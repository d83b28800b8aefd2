#![allow(clippy::unwrap_used, missing_docs)]
use softpid::control::{Pid, PidConfig};
use softpid::plant::{Finger, FingerDef, Plant, SimSettings};
use softpid::sim::reference::Scenario;
use softpid::sim::run_metrics;
use softpid::sim::runner::{RunOutcome, Sample, Trace};

fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|x| x.parse().unwrap())
        .collect();
    let (kp, ki, kd, ffon, fc) = (a[0], a[1], a[2], a[3], a[4]);
    let extra: Vec<(String, String)> = vec![];
    let mut def = FingerDef::default_finger();
    if let Ok(v) = std::env::var("SET") {
        for kv in v.split(';') {
            let (k, val) = kv.split_once('=').unwrap();
            def.set(k, val).unwrap();
        }
    }
    let _ = extra;
    let st = SimSettings::default();
    let u0 = std::env::var("U0")
        .map(|v| v.parse().unwrap())
        .unwrap_or(27.5);
    let chain = Finger::new(&FingerDef::default_finger(), &st).unwrap();
    let grid: Vec<(f64, f64)> = (0..=80)
        .map(|i| {
            let u = i as f64 * 0.5;
            (
                u,
                chain
                    .chain()
                    .delta_r(&chain.chain().equilibrium(u).unwrap()),
            )
        })
        .collect();
    let inv = |r: f64| -> f64 {
        for w in grid.windows(2) {
            if r <= w[1].1 || w[1].0 >= 40.0 {
                return w[0].0 + (r - w[0].1) * (w[1].0 - w[0].0) / (w[1].1 - w[0].1);
            }
        }
        0.0
    };
    let mut f = Finger::at_rest(&def, &st, u0).unwrap();
    let r0 = f.delta_r();
    let sc = Scenario::thesis(r0);
    let ts = 0.01;
    let r = sc.samples(ts);
    let mut pid = Pid::new(PidConfig::new(kp, ki, kd, ts)).unwrap();
    let mut ch = Vec::new();
    let mut samples = Vec::new();
    let tf_at: f64 = std::env::var("TF")
        .map(|v| v.parse().unwrap())
        .unwrap_or(0.0);
    let mut rprev = r[0];
    let rl: f64 = std::env::var("RL")
        .map(|v| v.parse().unwrap())
        .unwrap_or(1e9);
    let mut rf = r[0];
    for k in 0..r.len() {
        if tf_at != 0.0 && (k as f64 * ts - 33.0).abs() < 1e-9 {
            f.set_tip_force([0.0, tf_at]);
        }
        let y = f.measure(&mut ch);
        if k == 0 {
            pid.reset_bumpless(u0 - if ffon > 0.0 { inv(r[0]) - u0 } else { 0.0 }, r[k] - y);
        }
        let rnew = rf + (r[k] - rf).clamp(-rl * ts, rl * ts);
        let dr = rnew - rf;
        rf = rnew;
        let _ = rprev;
        rprev = r[k];
        let sgn = if dr > 1e-12 {
            1.0
        } else if dr < -1e-12 {
            -1.0
        } else {
            0.0
        };
        let uff = if ffon > 0.0 {
            inv(rf) - u0 + fc * sgn
        } else {
            0.0
        };
        let u = pid.step(r[k], y) + if ffon > 0.0 { uff } else { 0.0 };
        let u = if ffon > 0.0 { u } else { u };
        samples.push(Sample {
            t: k as f64 * ts,
            r: r[k],
            y,
            u,
            e: r[k] - y,
            saturated: false,
        });
        f.advance(u, ts).unwrap();
    }
    let tr = Trace {
        ts,
        samples,
        status: RunOutcome::Finished,
        planned: r.len(),
    };
    let m = run_metrics(&tr, &sc);
    let h = m.hold.unwrap();
    let s = m.step.unwrap();
    println!(
        "rmse_aff {:.5} main {:.5} hold ptp {:.4} 2A {:.4} f {:.2} step ok {} maxe {:.4} os {:.1}",
        m.after_first_flip.rmse,
        m.main.rmse,
        h.ptp_y,
        2.0 * h.amp_y,
        h.freq_y_hz,
        s.ok,
        s.max_abs_error_end,
        s.overshoot_pct
    );
    if std::env::var("DUMP").is_ok() {
        for x in tr.samples.iter().step_by(10) {
            println!("{:.2} {:.5} {:.5} {:.3}", x.t, x.r, x.y, x.u);
        }
    }
}
