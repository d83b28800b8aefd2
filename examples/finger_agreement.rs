//! Explore finger integration settings against the PyBullet reference (development aid):
//! `cargo run --release --example finger_agreement -- [se|tr|mid] STEP_S START_S` prints the
//! ΔR fit (whole record and t ≥ 2.5 s) and the joint-angle fits on `prbs_seed1_q.csv`, or on
//! REFERENCE.csv (with q columns) for FINGER.toml given as the 4th and 5th arguments.
#![allow(clippy::unwrap_used)]
use softpid::plant::{Finger, FingerDef, OdeMethod, Plant, SimSettings};

fn read(path: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

fn fit(y: &[f64], yh: &[f64]) -> f64 {
    let m = y.iter().sum::<f64>() / y.len() as f64;
    let e: f64 = y.iter().zip(yh).map(|(a, b)| (a - b).powi(2)).sum();
    let d: f64 = y.iter().map(|a| (a - m).powi(2)).sum();
    100.0 * (1.0 - (e / d).sqrt())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scheme = match args.get(1).map(|s| s.as_str()) {
        Some("se") => OdeMethod::SymplecticEuler,
        Some("mid") => OdeMethod::ImplicitMidpoint,
        _ => OdeMethod::Trapezoidal,
    };
    let step: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1e-3);
    let start: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(0.3);
    let reference = args
        .get(4)
        .cloned()
        .unwrap_or_else(|| "tests/data/reference/finger/prbs_seed1_q.csv".into());
    let rows = read(&reference);
    let def = match args.get(5) {
        Some(p) => FingerDef::load(std::path::Path::new(p)).unwrap(),
        None => FingerDef::default_finger(),
    };
    let nj = def.links.count;
    let modes = Finger::new(&def, &SimSettings::default())
        .unwrap()
        .modal_frequencies_hz(27.5)
        .unwrap();
    println!(
        "modes (Hz) at u = 27.5: {:.2?}",
        &modes[..modes.len().min(4)]
    );
    let mut s = SimSettings::uniform(scheme, step);
    s.start_duration = start;
    s.start_integrator = OdeMethod::SymplecticEuler;
    s.start_step = 1e-4;
    if args.get(1).map(|a| a.as_str()) == Some("default") {
        s = SimSettings::default();
    }
    let mut f = Finger::new(&def, &s).unwrap();
    println!("sub-steps (main, start): {:?}", f.sub_steps());
    let mut ch = Vec::new();
    let mut yh = Vec::new();
    let mut qs: Vec<Vec<f64>> = Vec::new();
    let t0 = std::time::Instant::now();
    for k in 0..rows.len() {
        yh.push(f.measure(&mut ch));
        qs.push(ch[..nj].to_vec());
        if k + 1 < rows.len() {
            f.advance(rows[k + 1][1], 0.01).unwrap();
        }
    }
    let el = t0.elapsed().as_secs_f64();
    let y: Vec<f64> = rows.iter().map(|r| r[2]).collect();
    println!(
        "scheme {scheme:?} step {step} start {start}: fit all {:.2} %, t>=2.5 {:.2} %  ({:.3} ms wall, {:?})",
        fit(&y, &yh),
        fit(&y[250..], &yh[250..]),
        el * 1e3,
        f.counters()
    );
    let mut qf = Vec::new();
    for j in 0..nj {
        let a: Vec<f64> = rows[250..].iter().map(|r| r[3 + j]).collect();
        let b: Vec<f64> = qs[250..].iter().map(|r| r[j]).collect();
        qf.push(format!("{:.1}", fit(&a, &b)));
    }
    println!("  joint fits t>=2.5: {}", qf.join(" "));
    let mr = y[250..].iter().sum::<f64>() / (y.len() - 250) as f64;
    let ms = yh[250..].iter().sum::<f64>() / (y.len() - 250) as f64;
    println!(
        "  mean t>=2.5 ref {mr:.4} sim {ms:.4}; y(2.49) ref {:.4} sim {:.4}",
        y[249], yh[249]
    );
    println!("  y[1..6] ref {:?}", &y[1..6]);
    println!("  y[1..6] sim {:?}", &yh[1..6]);
}
