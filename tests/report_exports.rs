//! The MATLAB and python-control exports (`softpid_controller.m`, `softpid_controller.py`):
//! the delay padding of the model lines, checked here in Rust, and the python-control lines
//! evaluated by python3 with python-control — the model's poles and DC gain, the noise
//! model's poles, the controller's poles and frequency response (exact tf, parallel and ideal
//! forms) and the closed-loop poles must equal the crate's own, for the example session and
//! for every discretisation of the PID. Without python3 + python-control the evaluating tests
//! fail under `CI` (`.ci/run` installs it with pip) and elsewhere return after printing why.
#![allow(clippy::unwrap_used)]

use std::process::Command;

use softpid::control::{C64, Derivative, Integrator, Pid, PidConfig, Tf};
use softpid::ident::Model;
use softpid::report::exports;
use softpid::session::Session;

mod session_common;

use session_common::common;

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/example.json");

/// The interpreter when it imports python-control, else `None` after saying why
/// (and failing under CI).
fn python_control() -> Option<&'static str> {
    let ok = Command::new("python3")
        .args(["-c", "import control, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    common::tool_present_or_skip(
        ok,
        "python3 with python-control",
        "the exported python-control lines were not evaluated (python3 -m pip install control)",
    )
    .then_some("python3")
}

/// Run `script` (Python) in `dir`; its stdout parsed as JSON.
fn run_python(py: &str, dir: &std::path::Path, script: &str) -> serde_json::Value {
    let f = dir.join("driver.py");
    std::fs::write(&f, script).unwrap();
    let out = Command::new(py).arg(&f).current_dir(dir).output().unwrap();
    assert!(
        out.status.success(),
        "python failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "python printed no JSON ({e}):\n{}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

/// Python code defining `dump(values)`: complex numbers as [re, im] pairs.
const PRELUDE: &str = r#"
import json, numpy as np, control as ct
def cx(v):
    return [[float(np.real(x)), float(np.imag(x))] for x in np.atleast_1d(v)]
def poles(sys):
    return cx(ct.poles(sys))
def freq(sys, ws, Ts):
    return cx([sys(np.exp(1j * w * Ts)) for w in ws])
"#;

fn complexes(v: &serde_json::Value) -> Vec<C64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| C64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

/// Largest distance between two root sets matched greedily (each python root to the
/// nearest unused crate root); panics when the counts differ.
fn root_distance(a: &[C64], b: &[C64]) -> f64 {
    assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
    let mut used = vec![false; b.len()];
    let mut worst: f64 = 0.0;
    for x in a {
        let (j, d) = b
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, y)| (j, (x - y).norm()))
            .min_by(|p, q| p.1.total_cmp(&q.1))
            .unwrap();
        used[j] = true;
        worst = worst.max(d);
    }
    worst
}

const WS: [f64; 4] = [0.3, 3.0, 30.0, 200.0];

fn max_rel(a: &[C64], b: &[C64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm() / y.norm().max(1e-300))
        .fold(0.0, f64::max)
}

#[test]
fn model_lines_pad_the_delay_as_the_crate_converts_to_z() {
    // na = 1, nb = 2, nk = 2: n = max(1, 2 + 2 − 1) = 3.
    let mut m = Model::from_polynomials(
        softpid::ident::Structure::Armax,
        0.01,
        2,
        vec![1.0, -0.9],
        vec![0.5, 0.25],
        vec![1.0, 0.3],
    )
    .unwrap();
    m.noise_variance = 0.001;
    let (num, den) = exports::model_z(&m);
    assert_eq!(num, vec![0.0, 0.0, 0.5, 0.25]);
    assert_eq!(den, vec![1.0, -0.9, 0.0, 0.0]);
    let g = Tf::from_model(&m).unwrap();
    assert_eq!(g.num().to_descending(), vec![0.5, 0.25]);
    assert_eq!(g.den().to_descending(), den);
    let py = exports::model_python(&m);
    assert!(
        py.contains("G = ct.TransferFunction([0.0, 0.0, 0.5, 0.25], [1.0, -0.9, 0.0, 0.0], dt=Ts)"),
        "{py}"
    );
    assert!(py.contains("H = ct.TransferFunction([1.0, 0.3], [1.0, -0.9], dt=Ts)"));
    let ml = exports::model_matlab(&m);
    assert!(ml.contains("B = [0.0 0.0 0.5 0.25];"), "{ml}");
    assert!(
        ml.contains("model = idpoly(A, B, C, 1, 1, 0.001, Ts);"),
        "{ml}"
    );
    assert!(ml.contains("G = tf(B, A, Ts, 'Variable', 'z^-1');"));
}

#[test]
fn matlab_controller_lines_name_the_discretisation_and_the_extra_integrator() {
    let mut cfg = PidConfig::new(2.0, 10.0, 0.05, 0.01);
    cfg.derivative = Derivative::Filtered { n: 100.0 };
    cfg.integrator = Integrator::Trapezoidal;
    let ml = exports::controller_matlab(&cfg).unwrap();
    assert!(
        ml.contains("Cpid = pid(kp, ki, kd, 1/N, Ts, 'IFormula', 'Trapezoidal', 'DFormula', 'BackwardEuler');"),
        "{ml}"
    );
    assert!(ml.contains(
        "Cstd = pidstd(kp, kp/ki, kd/kp, Td*N, Ts, 'IFormula', 'Trapezoidal', 'DFormula', 'BackwardEuler');"
    ));
    let thesis = exports::controller_matlab(&PidConfig::thesis(2.0, 10.0, 0.05, 0.01)).unwrap();
    assert!(thesis.contains(
        "Cpid = pid(kd, kp, 0, 0, Ts, 'IFormula', 'ForwardEuler') + ki*Ts/(z - 1)*tf(Ts, [1 -1], Ts);"
    ));
    assert!(thesis.contains("Cpar = minreal((kp + ki*Ts/(z - 1) + kd*(z - 1)/Ts)*Ts/(z - 1));"));
}

#[test]
fn python_control_lines_of_the_example_session_have_the_crates_poles_and_gains() {
    let Some(py) = python_control() else { return };
    let s = Session::load(std::path::Path::new(EXAMPLE)).unwrap().0;
    let dir = tempfile::tempdir().unwrap();
    let w = softpid::report::write_report(&s, dir.path()).unwrap();
    let file = w
        .exports
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "py"))
        .unwrap();
    assert!(
        w.exports
            .iter()
            .any(|p| p.file_name().unwrap() == "softpid_controller.m")
    );
    // The report shows the same lines.
    let html = std::fs::read_to_string(&w.html).unwrap();
    let text = std::fs::read_to_string(file).unwrap();
    let g_line = text.lines().find(|l| l.starts_with("G = ct.")).unwrap();
    assert!(html.contains(g_line), "report lacks {g_line}");
    let script = format!(
        "{PRELUDE}\nexec(open({file:?}).read())\nws = {WS:?}\nprint(json.dumps({{'g_poles': poles(G), 'g_dc': float(np.real(ct.dcgain(G))), 'h_poles': poles(H), 'c_poles': poles(C), 'c': freq(C, ws, Ts), 'c_par': freq(C_parallel, ws, Ts), 'c_ideal': freq(C_ideal, ws, Ts), 't_poles': poles(T)}}))\n",
        file = file.display().to_string()
    );
    let v = run_python(py, dir.path(), &script);
    let m = s.identification.model.as_ref().unwrap();
    let g = Tf::from_model(m).unwrap();
    let gp = g.poles().unwrap();
    let d_g = root_distance(&complexes(&v["g_poles"]), &gp);
    let dc_py = v["g_dc"].as_f64().unwrap();
    let dc = g.dc_gain().unwrap();
    let h = Tf::from_q_inv(&m.c, &m.a, 0, m.ts).unwrap();
    let d_h = root_distance(&complexes(&v["h_poles"]), &h.poles().unwrap());
    let cfg = &s.controller.result.as_ref().unwrap().pid;
    let c = Pid::new(cfg.clone()).unwrap().tf().unwrap();
    let d_c = root_distance(&complexes(&v["c_poles"]), &c.poles().unwrap());
    let cw: Vec<C64> = WS.iter().map(|w| c.freq_response(*w)).collect();
    let e_c = max_rel(&complexes(&v["c"]), &cw);
    let e_par = max_rel(&complexes(&v["c_par"]), &cw);
    let e_ideal = max_rel(&complexes(&v["c_ideal"]), &cw);
    let stored: Vec<C64> = s
        .controller
        .result
        .as_ref()
        .unwrap()
        .closed_loop_poles
        .iter()
        .map(|p| C64::new(p[0], p[1]))
        .collect();
    let d_t = root_distance(&complexes(&v["t_poles"]), &stored);
    println!(
        "python-control vs softpid: G poles {d_g:.2e}, DC gain {dc_py} vs {dc} (rel {:.2e}), H poles {d_h:.2e}, C poles {d_c:.2e}, C(e^jwTs) rel {e_c:.2e} (parallel {e_par:.2e}, ideal {e_ideal:.2e}), closed-loop poles {d_t:.2e}",
        ((dc_py - dc) / dc).abs()
    );
    assert!(d_g < 1e-9, "G poles differ by {d_g}");
    assert!(((dc_py - dc) / dc).abs() < 1e-9, "DC gain {dc_py} vs {dc}");
    assert!(d_h < 1e-9, "H poles differ by {d_h}");
    assert!(d_c < 1e-6, "C poles differ by {d_c}");
    assert!(
        e_c < 1e-10 && e_par < 1e-9 && e_ideal < 1e-9,
        "C differs: {e_c} {e_par} {e_ideal}"
    );
    assert!(d_t < 1e-7, "closed-loop poles differ by {d_t}");
}

#[test]
fn python_control_controller_lines_match_every_discretisation() {
    let Some(py) = python_control() else { return };
    let ts = 0.01;
    let mut cfgs = Vec::new();
    cfgs.push(PidConfig::thesis(0.8, 12.0, 0.004, ts));
    for integ in [
        Integrator::ForwardEuler,
        Integrator::BackwardEuler,
        Integrator::Trapezoidal,
    ] {
        for der in [Derivative::Backward, Derivative::Filtered { n: 80.0 }] {
            for extra in [false, true] {
                let mut c = PidConfig::new(0.8, 12.0, 0.004, ts);
                c.integrator = integ;
                c.derivative = der;
                c.extra_integrator = extra;
                cfgs.push(c);
            }
        }
    }
    // Unused terms: PI (kd = 0) and PD (ki = 0).
    cfgs.push(PidConfig::new(0.8, 12.0, 0.0, ts));
    cfgs.push(PidConfig::new(0.8, 0.0, 0.004, ts));
    let dir = tempfile::tempdir().unwrap();
    let mut script = format!("{PRELUDE}\nws = {WS:?}\nout = []\n");
    for (i, cfg) in cfgs.iter().enumerate() {
        let f = dir.path().join(format!("c{i}.py"));
        let text = format!(
            "import control as ct\n{}",
            exports::controller_python(cfg).unwrap()
        );
        std::fs::write(&f, text).unwrap();
        script.push_str(&format!(
            "exec(open({:?}).read())\nout.append({{'poles': poles(C), 'c': freq(C, ws, Ts), 'par': freq(C_parallel, ws, Ts), 'ideal': freq(C_ideal, ws, Ts)}})\n",
            f.display().to_string()
        ));
    }
    script.push_str("print(json.dumps(out))\n");
    let v = run_python(py, dir.path(), &script);
    for (i, cfg) in cfgs.iter().enumerate() {
        let c = Pid::new(cfg.clone()).unwrap().tf().unwrap();
        let cw: Vec<C64> = WS.iter().map(|w| c.freq_response(*w)).collect();
        let r = &v[i];
        let d = root_distance(&complexes(&r["poles"]), &c.poles().unwrap());
        let e = [
            max_rel(&complexes(&r["c"]), &cw),
            max_rel(&complexes(&r["par"]), &cw),
            max_rel(&complexes(&r["ideal"]), &cw),
        ];
        println!(
            "{:?}/{:?}/extra {}: poles {d:.1e}, C(e^jwTs) rel {:.1e} {:.1e} {:.1e}",
            cfg.integrator, cfg.derivative, cfg.extra_integrator, e[0], e[1], e[2]
        );
        // A double pole at z = 1 (the extra integrator with an integral term) is fixed by the
        // coefficients only to about √ε ≈ 1.5e-8; simple poles to rounding.
        assert!(d < 1e-6, "config {i}: poles differ by {d}");
        assert!(e.iter().all(|x| *x < 1e-9), "config {i}: C differs {e:?}");
    }
}
