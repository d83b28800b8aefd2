//! The model and the controller as lines a control researcher pastes into MATLAB or Python:
//! `softpid_controller.m` (System Identification and Control System Toolboxes) and
//! `softpid_controller.py` (python-control), written beside `softpid_controller.c`, and shown
//! in the report.
//!
//! **Model** (docs/architecture.md §3.5): A(q) y(t) = B(q) u(t) + C(q) e(t) with
//! A = 1 + a₁q⁻¹ + … + a_na q⁻ⁿᵃ, B = q⁻ⁿᵏ(b₀ + … + b_{nb−1} q⁻⁽ⁿᵇ⁻¹⁾), C = 1 + c₁q⁻¹ + …,
//! e white with variance λ (cm²), Ts in s, u in actuation units, y = ΔR in cm (deviations
//! from the detrending means when the model was fitted on detrended data).
//!
//! - MATLAB: `idpoly(A, B, C, 1, 1, λ, Ts)` with B written with its nk leading zeros, as
//!   MATLAB's B(q) holds the delay; `tf(B, A, Ts, 'Variable', 'z^-1')` for G.
//! - python-control (descending powers of z): G(z) = q⁻ⁿᵏB/A multiplied by zⁿ,
//!   n = max(na, nk + nb − 1): numerator `[0]·nk + [b₀ … b_{nb−1}] + [0]·(n − nk − nb + 1)`,
//!   denominator `[1, a₁ … a_na] + [0]·(n − na)`; `ct.TransferFunction(num, den, dt=Ts)`. The
//!   noise model H = C/A likewise with n = max(na, nc).
//!
//! **Controller** (docs/architecture.md §3.8, [`crate::control::pid`]): the parallel form
//! C(z) = kp + ki·I(z) + kd·D(z), times Ts/(z − 1) with the extra integrator, e = r − y in cm,
//! u in actuation units, kp, ki (1/s), kd (s); I(z) = Ts/(z−1), Ts·z/(z−1) or
//! (Ts/2)(z+1)/(z−1); D(z) = (z−1)/Ts, (z−1)/(Ts·z) or N(z−1)/((1 + N·Ts)z − 1). Written as
//!
//! - the exact transfer function of [`Pid::tf`] (`tf(num, den, Ts)` / `ct.TransferFunction`),
//!   the linear part of what `softpid_controller.c` computes;
//! - the same in the parallel form as an expression in z, and the ideal form
//!   Kp·(1 + I(z)/Ti + Td·D(z)) with Kp = kp, Ti = kp/ki (s), Td = kd/kp (s), the
//!   discretisation of Kp(1 + 1/(Ti s) + Td s);
//! - MATLAB's `pid(Kp, Ki, Kd, Tf, Ts, 'IFormula', …, 'DFormula', …)` (C = Kp + Ki·IF(z) +
//!   Kd/(Tf + DF(z))) and `pidstd(Kp, Ti, Td, N, Ts, …)` (C = Kp(1 + IF(z)/Ti +
//!   Td/(Td/N + DF(z)))): softpid's backward derivative is Tf = 0 with DFormula BackwardEuler,
//!   the filtered one Tf = 1/N with BackwardEuler (pidstd's N = Td·N); the forward
//!   derivative is improper alone and has no `pid` object (MATLAB refuses it): with the extra
//!   integrator it is written as kd + kp·Ts/(z−1) + ki·I(z)·Ts/(z−1).
//!
//! What is not linear is said in a comment and left out: output limits and anti-windup, the
//! integrator dead-band, the reference feed-forward (a table outside the loop) and the bumpless
//! bias. Numbers are written in shortest round-trip form, so they read back bit-identical.

use std::fmt::Write as _;

use crate::control::{ControlError, Derivative, Integrator, Pid, PidConfig};
use crate::ident::Model;
use crate::session::Session;

use super::ccode::c_double;

/// A vector of numbers, `[a, b, c]` (Python) or `[a b c]` (MATLAB, `sep` = " ").
fn vector(v: &[f64], sep: &str) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| c_double(*x)).collect::<Vec<_>>().join(sep)
    )
}

/// The model's G(z) = q⁻ⁿᵏB/A in descending powers of z (numerator, denominator), padded
/// as the module header says.
pub fn model_z(m: &Model) -> (Vec<f64>, Vec<f64>) {
    let na = m.a.len().saturating_sub(1);
    let nb = m.b.len();
    let n = na.max(m.nk + nb.saturating_sub(1));
    let mut num = vec![0.0; m.nk];
    num.extend_from_slice(&m.b);
    num.resize(n + 1, 0.0);
    let mut den = m.a.clone();
    den.resize(n + 1, 0.0);
    (num, den)
}

/// The noise model H(z) = C/A in descending powers of z (numerator, denominator).
pub fn noise_z(m: &Model) -> (Vec<f64>, Vec<f64>) {
    let n = m.a.len().max(m.c.len());
    let mut num = m.c.clone();
    num.resize(n, 0.0);
    let mut den = m.a.clone();
    den.resize(n, 0.0);
    (num, den)
}

fn model_comment(m: &Model, c: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{c} {} model [na nb nc nk] = [{} {} {} {}], Ts = {} s: A(q) y(t) = B(q) u(t) + C(q) e(t),",
        m.structure.name().to_uppercase(),
        m.na(),
        m.nb(),
        m.nc(),
        m.nk,
        c_double(m.ts)
    );
    let _ = writeln!(
        o,
        "{c} u in actuation units, y = tip bending dR in cm, e white noise of variance {} cm^2.",
        c_double(m.noise_variance)
    );
    match m.offsets() {
        Some(off) => {
            let _ = writeln!(
                o,
                "{c} Fitted on detrended data: u and y are deviations from u0 = {}, y0 = {} cm.",
                c_double(off.u),
                c_double(off.y)
            );
        }
        None => {
            let _ = writeln!(o, "{c} Fitted on the data as measured (not detrended).");
        }
    }
    o
}

/// The model as MATLAB lines: `A`, `B` (nk leading zeros), `C`, `model = idpoly(…)` and
/// `G = tf(B, A, Ts, 'Variable', 'z^-1')`.
pub fn model_matlab(m: &Model) -> String {
    let mut o = model_comment(m, "%");
    let mut b = vec![0.0; m.nk];
    b.extend_from_slice(&m.b);
    let _ = writeln!(o, "Ts = {};", c_double(m.ts));
    let _ = writeln!(o, "A = {};", vector(&m.a, " "));
    let _ = writeln!(
        o,
        "B = {};  % the delay nk = {} as leading zeros",
        vector(&b, " "),
        m.nk
    );
    let _ = writeln!(o, "C = {};", vector(&m.c, " "));
    let _ = writeln!(
        o,
        "model = idpoly(A, B, C, 1, 1, {}, Ts);  % idpoly(A,B,C,D,F,NoiseVariance,Ts)",
        c_double(m.noise_variance)
    );
    let _ = writeln!(
        o,
        "G = tf(B, A, Ts, 'Variable', 'z^-1');  % the plant u -> y"
    );
    o
}

/// The model as python-control lines: `G = ct.TransferFunction(num, den, dt=Ts)` (padded
/// for the delay, see the module header), the noise model `H` and its variance.
pub fn model_python(m: &Model) -> String {
    let mut o = model_comment(m, "#");
    let (num, den) = model_z(m);
    let n = num.len() - 1;
    let _ = writeln!(o, "Ts = {}", c_double(m.ts));
    let _ = writeln!(
        o,
        "# G(z) = q^-nk B(q^-1)/A(q^-1) times z^{n} (n = max(na, nk + nb - 1)), descending powers of z"
    );
    let _ = writeln!(
        o,
        "G = ct.TransferFunction({}, {}, dt=Ts)",
        vector(&num, ", "),
        vector(&den, ", ")
    );
    let (hn, hd) = noise_z(m);
    let _ = writeln!(o, "# noise model H(z) = C/A (e -> y)");
    let _ = writeln!(
        o,
        "H = ct.TransferFunction({}, {}, dt=Ts)",
        vector(&hn, ", "),
        vector(&hd, ", ")
    );
    let _ = writeln!(o, "noise_variance = {}", c_double(m.noise_variance));
    o
}

/// I(z) as an expression in `z` and `Ts` (same text in MATLAB and Python).
fn integrator_expr(i: Integrator) -> &'static str {
    match i {
        Integrator::ForwardEuler => "Ts/(z - 1)",
        Integrator::BackwardEuler => "Ts*z/(z - 1)",
        Integrator::Trapezoidal => "Ts/2*(z + 1)/(z - 1)",
    }
}

/// D(z) as an expression in `z`, `Ts` and `N`.
fn derivative_expr(d: Derivative) -> &'static str {
    match d {
        Derivative::Forward => "(z - 1)/Ts",
        Derivative::Backward => "(z - 1)/(Ts*z)",
        Derivative::Filtered { .. } => "N*(z - 1)/((1 + N*Ts)*z - 1)",
    }
}

fn iformula(i: Integrator) -> &'static str {
    match i {
        Integrator::ForwardEuler => "ForwardEuler",
        Integrator::BackwardEuler => "BackwardEuler",
        Integrator::Trapezoidal => "Trapezoidal",
    }
}

/// The parallel-form expression kp + ki·I(z) + kd·D(z) (× Ts/(z − 1)), unused terms left out.
fn parallel_expr(cfg: &PidConfig) -> String {
    let mut terms = vec!["kp".to_string()];
    if cfg.ki != 0.0 {
        terms.push(format!("ki*{}", integrator_expr(cfg.integrator)));
    }
    if cfg.kd != 0.0 {
        terms.push(format!("kd*{}", derivative_expr(cfg.derivative)));
    }
    let sum = terms.join(" + ");
    if cfg.extra_integrator {
        format!("({sum})*Ts/(z - 1)")
    } else {
        sum
    }
}

/// The ideal-form expression Kp·(1 + I(z)/Ti + Td·D(z)) (× Ts/(z − 1)); `None` when kp = 0.
fn ideal_expr(cfg: &PidConfig) -> Option<String> {
    if cfg.kp == 0.0 {
        return None;
    }
    let mut terms = vec!["1".to_string()];
    if cfg.ki != 0.0 {
        terms.push(format!("{}/Ti", integrator_expr(cfg.integrator)));
    }
    if cfg.kd != 0.0 {
        terms.push(format!("Td*{}", derivative_expr(cfg.derivative)));
    }
    let e = format!("Kp*({})", terms.join(" + "));
    Some(if cfg.extra_integrator {
        format!("{e}*Ts/(z - 1)")
    } else {
        e
    })
}

/// The comment lines on what the exported transfer functions leave out.
fn nonlinear_comment(cfg: &PidConfig, c: &str) -> String {
    let mut parts = Vec::new();
    if let Some((lo, hi)) = cfg.limits {
        parts.push(format!(
            "the output limits [{}, {}] with {}",
            c_double(lo),
            c_double(hi),
            cfg.anti_windup.describe()
        ));
    }
    if cfg.dead_band > 0.0 {
        parts.push(format!(
            "the integrator dead-band |e| < {} cm",
            c_double(cfg.dead_band)
        ));
    }
    if cfg.feed_forward.is_some() {
        parts.push(
            "the reference feed-forward u_ff(r) (an inverse static-map table with a Coulomb term and a rate limit, added outside the loop: C(z) and the loop are unchanged by it)"
                .to_string(),
        );
    }
    parts.push("the bumpless start's constant bias".to_string());
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{c} Not linear, so not in these transfer functions (softpid_controller.c has them): {}.",
        parts.join("; ")
    );
    o
}

fn controller_comment(cfg: &PidConfig, c: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{c} Controller: e = r - y (cm) -> u (actuation units), parallel form C(z) = kp + ki*I(z) + kd*D(z){}",
        if cfg.extra_integrator {
            ", times the extra integrator Ts/(z - 1)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        o,
        "{c} with I(z) = {} and D(z) = {}.",
        integrator_expr(cfg.integrator),
        derivative_expr(cfg.derivative)
    );
    o.push_str(&nonlinear_comment(cfg, c));
    o
}

/// Gain and filter definitions shared by both languages (`;` ends a MATLAB statement).
fn gains(cfg: &PidConfig, end: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "Ts = {}{end}", c_double(cfg.ts));
    let _ = writeln!(o, "kp = {}{end}", c_double(cfg.kp));
    let _ = writeln!(o, "ki = {}{end}  % 1/s", c_double(cfg.ki));
    let _ = writeln!(o, "kd = {}{end}  % s", c_double(cfg.kd));
    if let Derivative::Filtered { n } = cfg.derivative {
        let _ = writeln!(o, "N = {}{end}  % derivative filter, rad/s", c_double(n));
    }
    // The output limits and the anti-windup, as numbers a saturation block and a
    // back-calculation gain Kb = 1/Tt take (docs/architecture.md §3.12).
    if let Some((lo, hi)) = cfg.limits {
        let _ = writeln!(
            o,
            "u_min = {}{end}  % output limits, actuation units",
            c_double(lo)
        );
        let _ = writeln!(o, "u_max = {}{end}", c_double(hi));
        if let crate::control::AntiWindup::BackCalculation { tt } = cfg.anti_windup {
            let _ = writeln!(
                o,
                "Tt = {}{end}  % back-calculation tracking time, s (Kb = 1/Tt)",
                c_double(tt)
            );
        }
    }
    o
}

/// The controller as MATLAB lines: the exact `tf`, the parallel and ideal forms in z, and the
/// `pid`/`pidstd` objects where MATLAB can hold them (see the module header).
pub fn controller_matlab(cfg: &PidConfig) -> Result<String, ControlError> {
    let c = Pid::new(cfg.clone())?.tf()?;
    let mut o = controller_comment(cfg, "%");
    o.push_str(&gains(cfg, ";"));
    let _ = writeln!(
        o,
        "Cz = tf({}, {}, Ts);  % the exact C(z), descending powers of z",
        vector(&c.num().to_descending(), " "),
        vector(&c.den().to_descending(), " ")
    );
    let _ = writeln!(o, "z = tf('z', Ts);");
    let _ = writeln!(
        o,
        "Cpar = minreal({});  % parallel form",
        parallel_expr(cfg)
    );
    if let Some(e) = ideal_expr(cfg) {
        let _ = writeln!(
            o,
            "Kp = kp; Ti = kp/ki; Td = kd/kp;  % ideal form Kp*(1 + 1/(Ti*s) + Td*s), Ti and Td in s"
        );
        let _ = writeln!(o, "Cideal = minreal({e});");
    }
    let integ = iformula(cfg.integrator);
    let extra = if cfg.extra_integrator {
        "*tf(Ts, [1 -1], Ts)"
    } else {
        ""
    };
    match cfg.derivative {
        Derivative::Forward => {
            let _ = writeln!(
                o,
                "% MATLAB's pid cannot hold the forward derivative kd*(z - 1)/Ts (improper alone); with the"
            );
            let _ = writeln!(
                o,
                "% extra integrator the controller is kd + kp*Ts/(z - 1) + ki*I(z)*Ts/(z - 1):"
            );
            let _ = writeln!(
                o,
                "Cpid = pid(kd, kp, 0, 0, Ts, 'IFormula', 'ForwardEuler') + ki*{}*tf(Ts, [1 -1], Ts);",
                integrator_expr(cfg.integrator)
            );
        }
        d => {
            let (tf_, nstd) = match d {
                Derivative::Filtered { .. } => ("1/N", "Td*N"),
                _ => ("0", "Inf"),
            };
            let _ = writeln!(
                o,
                "Cpid = pid(kp, ki, kd, {tf_}, Ts, 'IFormula', '{integ}', 'DFormula', 'BackwardEuler'){extra};"
            );
            if cfg.kp != 0.0 {
                let ti = if cfg.ki == 0.0 { "Inf" } else { "kp/ki" };
                let nstd = if cfg.kd == 0.0 { "Inf" } else { nstd };
                let _ = writeln!(
                    o,
                    "Cstd = pidstd(kp, {ti}, kd/kp, {nstd}, Ts, 'IFormula', '{integ}', 'DFormula', 'BackwardEuler'){extra};"
                );
            }
        }
    }
    Ok(o)
}

/// The controller as python-control lines: the exact `C = ct.TransferFunction(…)`, and the
/// parallel (`C_parallel`) and ideal (`C_ideal`) forms as expressions in z (python-control
/// has no discrete PID object).
pub fn controller_python(cfg: &PidConfig) -> Result<String, ControlError> {
    let c = Pid::new(cfg.clone())?.tf()?;
    let mut o = controller_comment(cfg, "#");
    o.push_str(&gains(cfg, "").replace("  % ", "  # "));
    let _ = writeln!(
        o,
        "C = ct.TransferFunction({}, {}, dt=Ts)  # the exact C(z), descending powers of z",
        vector(&c.num().to_descending(), ", "),
        vector(&c.den().to_descending(), ", ")
    );
    let _ = writeln!(o, "z = ct.TransferFunction([1, 0], [1], dt=Ts)");
    let _ = writeln!(o, "C_parallel = {}", parallel_expr(cfg));
    match ideal_expr(cfg) {
        Some(e) => {
            let _ = writeln!(
                o,
                "Kp = kp; Ti = {}; Td = kd/kp  # ideal form Kp*(1 + 1/(Ti*s) + Td*s), Ti and Td in s",
                if cfg.ki == 0.0 {
                    "float('inf')"
                } else {
                    "kp/ki"
                }
            );
            let _ = writeln!(o, "C_ideal = {e}");
        }
        None => {
            let _ = writeln!(o, "# no ideal form: kp = 0");
        }
    }
    Ok(o)
}

fn header(s: &Session, c: &str, what: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{c} softpid {} export ({what}) of session \"{}\".",
        env!("CARGO_PKG_VERSION"),
        s.name.replace(['\n', '\r'], " ")
    );
    if let Some(a) = &s.verification.adopted
        && a.kind == crate::session::AdoptionKind::NoneQualified
    {
        let _ = writeln!(
            o,
            "{c} NOT VERIFIED on the plant: {}",
            a.verdict.replace(['\n', '\r'], " ")
        );
    }
    o
}

/// `softpid_controller.m`: the session's model and controller as MATLAB lines and the loop
/// `L = Cz*G`, `T = feedback(L, 1)`; `None` without a model.
pub fn matlab_script(s: &Session) -> Option<String> {
    let m = s.identification.model.as_ref()?;
    let mut o = header(s, "%", "System Identification / Control System Toolbox");
    o.push('\n');
    o.push_str(&model_matlab(m));
    if let Some(r) = &s.controller.result
        && let Ok(c) = controller_matlab(&r.pid)
    {
        o.push('\n');
        o.push_str(&c);
        o.push('\n');
        let _ = writeln!(
            o,
            "L = Cz*G;  % the loop softpid analyses (negative unity feedback)"
        );
        let _ = writeln!(o, "T = feedback(L, 1);");
    }
    Some(o)
}

/// `softpid_controller.py`: the session's model and controller as python-control lines and
/// the loop `L = C*G`, `T = ct.feedback(L, 1)`; `None` without a model.
pub fn python_script(s: &Session) -> Option<String> {
    let m = s.identification.model.as_ref()?;
    let mut o = header(s, "#", "python-control");
    o.push_str("import control as ct\n\n");
    o.push_str(&model_python(m));
    if let Some(r) = &s.controller.result
        && let Ok(c) = controller_python(&r.pid)
    {
        o.push('\n');
        o.push_str(&c);
        o.push('\n');
        let _ = writeln!(
            o,
            "L = C*G  # the loop softpid analyses (negative unity feedback)"
        );
        let _ = writeln!(o, "T = ct.feedback(L, 1)");
    }
    Some(o)
}
