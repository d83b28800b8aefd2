#![allow(clippy::unwrap_used)]
use softpid::plant::{Finger, FingerDef, Integrator, Plant, SimSettings};
fn main() {
    for fric in ["0.4", "0.0"] {
        let mut def = FingerDef::default_finger();
        def.set("joints.friction", fric).unwrap();
        let s = SimSettings::uniform(Integrator::SymplecticEuler, 2e-3);
        let mut f = Finger::new(&def, &s).unwrap();
        let mut qmax: f64 = 0.0;
        let mut res = Ok(());
        for _ in 0..500 {
            res = f.advance(27.5, 0.01);
            if res.is_err() {
                break;
            }
            qmax = qmax.max(f.q().iter().fold(0.0f64, |a, b| a.max(b.abs())));
        }
        println!("friction {fric}: {res:?} qmax {qmax} t {}", f.time());
    }
    // step fit with fine
    for s in [SimSettings::default(), SimSettings::fine()] {
        let mut f = Finger::new(&FingerDef::default_finger(), &s).unwrap();
        for _ in 0..500 {
            f.advance(25.0, 0.01).unwrap();
        }
        println!("y at step instant {:.6}", f.delta_r());
    }
}
