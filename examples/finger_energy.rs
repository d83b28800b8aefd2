//! Energy drift probe (development aid).
#![allow(clippy::unwrap_used)]
use softpid::plant::{Finger, FingerDef, Integrator, Plant, SimSettings};

fn main() {
    let mut def = FingerDef::default_finger();
    def.set("joints.friction", "0.0").unwrap();
    def.set("environment.link_damping", "false").unwrap();
    for (scheme, h) in [
        (Integrator::ImplicitMidpoint, 1e-4),
        (Integrator::ImplicitMidpoint, 5e-5),
        (Integrator::ImplicitMidpoint, 2e-5),
        (Integrator::Trapezoidal, 1e-3),
        (Integrator::Trapezoidal, 1e-4),
        (Integrator::SymplecticEuler, 1e-4),
        (Integrator::SymplecticEuler, 1e-5),
    ] {
        let s = SimSettings::uniform(scheme, h);
        let mut f = Finger::at_rest(&def, &s, 25.0).unwrap();
        f.advance(27.5, 1e-12).unwrap(); // set p
        let e0 = f.energy();
        let mut emax: f64 = 0.0;
        let mut e_end = e0;
        for _ in 0..1000 {
            f.advance(27.5, 0.01).unwrap();
            e_end = f.energy();
            emax = emax.max((e_end - e0).abs());
        }
        let mut eq = Finger::at_rest(&def, &s, 27.5).unwrap();
        let kin_scale = e0 - eq.energy();
        println!(
            "{scheme:?} {h}: E0 {e0:.6e}, max |dE| {emax:.3e} rel {:.3e}, end rel {:.3e}",
            emax / kin_scale,
            (e_end - e0) / kin_scale
        );
    }
}
