//! Discrete transfer functions G(z) = N(z)/D(z) in positive powers of z, sample time `ts`
//! in s, with a monic denominator (normalised on construction: an unnormalised
//! denominator such as python-control's `[Ts, −Ts]` is what produced its spurious margins).
//!
//! From a model (docs/architecture.md §3): G(z) = q⁻ⁿᵏ B(q⁻¹)/A(q⁻¹) with q⁻¹ = z⁻¹; multiplying by zⁿ,
//! n = max(na, nk + nb − 1), gives N(z) = Σⱼ bⱼ z^{n−nk−j} and D(z) = Σᵢ aᵢ z^{n−i}.
//! Simulation ([`Tf::simulate`]) runs the same difference equation back in q⁻¹, so a
//! model's G and its simulation agree sample for sample (y_k uses u_{k−nk}, …).
//!
//! ```
//! use softpid::control::{Poly, Tf, C64};
//! // G(z) = 0.5/(z − 0.5): one-sample delay, unit DC gain.
//! let g = Tf::new(Poly::new(vec![0.5]), Poly::new(vec![-0.5, 1.0]), 0.01).unwrap();
//! assert!((g.dc_gain().unwrap() - 1.0).abs() < 1e-15);
//! let y = g.step(4).unwrap();
//! assert_eq!(y, vec![0.0, 0.5, 0.75, 0.875]);
//! // Unity feedback: T = G/(1+G) = 0.5/z — the closed-loop pole is at 0.
//! let t = g.unity_feedback().unwrap();
//! assert!(t.poles().unwrap()[0].norm() < 1e-15);
//! assert!((g.eval(C64::new(1.0, 0.0)).re - 1.0).abs() < 1e-15);
//! ```

use serde::{Deserialize, Serialize};

use super::ControlError;
use crate::ident::Model;
use crate::poly::{C64, Poly, real_factor};

/// A discrete transfer function N(z)/D(z), D monic, sample time `ts` (s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tf {
    num: Poly,
    den: Poly,
    ts: f64,
}

fn check_ts(ts: f64) -> Result<(), ControlError> {
    if ts.is_finite() && ts > 0.0 {
        Ok(())
    } else {
        Err(ControlError::BadSampleTime(ts))
    }
}

impl Tf {
    /// N/D with sample time `ts`; D is normalised to be monic. Errors on D = 0, non-finite
    /// coefficients or a bad sample time. Improper ratios are allowed (intermediate results
    /// such as a forward derivative); [`Tf::simulate`] checks properness.
    pub fn new(num: Poly, den: Poly, ts: f64) -> Result<Self, ControlError> {
        check_ts(ts)?;
        if !num.is_finite() {
            return Err(ControlError::NotFinite { what: "numerator" });
        }
        if !den.is_finite() {
            return Err(ControlError::NotFinite {
                what: "denominator",
            });
        }
        if den.is_zero() {
            return Err(ControlError::ZeroDenominator);
        }
        let l = den.leading();
        Ok(Self {
            num: num.scale(1.0 / l),
            den: den.scale(1.0 / l),
            ts,
        })
    }

    /// A constant gain k.
    pub fn gain(k: f64, ts: f64) -> Result<Self, ControlError> {
        Self::new(Poly::constant(k), Poly::constant(1.0), ts)
    }

    /// The forward-Euler integrator Ts/(z − 1) (the extra integrator of docs/architecture.md §3).
    pub fn integrator(ts: f64) -> Result<Self, ControlError> {
        Self::new(Poly::constant(ts), Poly::new(vec![-1.0, 1.0]), ts)
    }

    /// G(z) = q⁻ⁿᵏB(q⁻¹)/A(q⁻¹) of a model (validated first), as a ratio in z.
    pub fn from_model(m: &Model) -> Result<Self, ControlError> {
        m.validate()?;
        Self::from_q_inv(&m.b, &m.a, m.nk, m.ts)
    }

    /// q⁻ⁿᵏ·b(q⁻¹)/a(q⁻¹) from raw q⁻¹ coefficient vectors (`a[0]` ≠ 0).
    pub fn from_q_inv(b: &[f64], a: &[f64], nk: usize, ts: f64) -> Result<Self, ControlError> {
        let na = a.len().saturating_sub(1);
        let nbk = nk + b.len().saturating_sub(1);
        let n = na.max(nbk);
        let mut bq = vec![0.0; nk];
        bq.extend_from_slice(b);
        Self::new(Poly::from_q_inv(&bq, n), Poly::from_q_inv(a, n), ts)
    }

    /// Numerator N(z).
    pub fn num(&self) -> &Poly {
        &self.num
    }

    /// Denominator D(z) (monic).
    pub fn den(&self) -> &Poly {
        &self.den
    }

    /// Sample time in s.
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// deg D − deg N (negative when improper; the zero transfer function counts as
    /// strictly proper with relative degree deg D + 1).
    pub fn relative_degree(&self) -> isize {
        if self.num.is_zero() {
            return self.den.degree() as isize + 1;
        }
        self.den.degree() as isize - self.num.degree() as isize
    }

    /// True when deg N ≤ deg D (causal).
    pub fn is_proper(&self) -> bool {
        self.relative_degree() >= 0
    }

    fn same_ts(&self, o: &Tf) -> Result<(), ControlError> {
        if (self.ts - o.ts).abs() > 1e-12 * self.ts.max(o.ts) {
            Err(ControlError::SampleTimeMismatch(self.ts, o.ts))
        } else {
            Ok(())
        }
    }

    /// Series connection self·other.
    pub fn series(&self, o: &Tf) -> Result<Tf, ControlError> {
        self.same_ts(o)?;
        Tf::new(&self.num * &o.num, &self.den * &o.den, self.ts)
    }

    /// Parallel connection self + other (denominators multiplied; equal denominators are
    /// kept once).
    pub fn parallel(&self, o: &Tf) -> Result<Tf, ControlError> {
        self.same_ts(o)?;
        if self.den == o.den {
            return Tf::new(&self.num + &o.num, self.den.clone(), self.ts);
        }
        Tf::new(
            &(&self.num * &o.den) + &(&o.num * &self.den),
            &self.den * &o.den,
            self.ts,
        )
    }

    /// Scalar multiple k·G.
    pub fn scale(&self, k: f64) -> Result<Tf, ControlError> {
        Tf::new(self.num.scale(k), self.den.clone(), self.ts)
    }

    /// Negative feedback self/(1 + self·h) with `h` in the feedback path.
    pub fn feedback(&self, h: &Tf) -> Result<Tf, ControlError> {
        self.same_ts(h)?;
        Tf::new(
            &self.num * &h.den,
            &(&self.den * &h.den) + &(&self.num * &h.num),
            self.ts,
        )
    }

    /// Unity negative feedback T = L/(1 + L) = N/(D + N).
    pub fn unity_feedback(&self) -> Result<Tf, ControlError> {
        Tf::new(self.num.clone(), &self.den + &self.num, self.ts)
    }

    /// Sensitivity S = 1/(1 + L) = D/(D + N).
    pub fn sensitivity(&self) -> Result<Tf, ControlError> {
        Tf::new(self.den.clone(), &self.den + &self.num, self.ts)
    }

    /// G(z) at a complex point.
    pub fn eval(&self, z: C64) -> C64 {
        self.num.eval_complex(z) / self.den.eval_complex(z)
    }

    /// Frequency response G(e^{jω·ts}), ω in rad/s.
    pub fn freq_response(&self, w: f64) -> C64 {
        self.eval(C64::from_polar(1.0, w * self.ts))
    }

    /// DC gain G(1); `None` when G has a pole at z = 1 (D(1) = 0).
    pub fn dc_gain(&self) -> Option<f64> {
        let d = self.den.eval(1.0);
        (d != 0.0).then(|| self.num.eval(1.0) / d)
    }

    /// Poles (roots of D).
    pub fn poles(&self) -> Result<Vec<C64>, ControlError> {
        Ok(self.den.roots()?)
    }

    /// Zeros (roots of N; none for N = 0).
    pub fn zeros(&self) -> Result<Vec<C64>, ControlError> {
        if self.num.is_zero() {
            return Ok(Vec::new());
        }
        Ok(self.num.roots()?)
    }

    /// Minimal realisation: cancel every pole–zero pair closer than `tol`·max(1, |p|), by
    /// dividing the common real factors out of N and D (the gain is preserved exactly).
    pub fn minreal(&self, tol: f64) -> Result<Tf, ControlError> {
        if self.num.is_zero() {
            return Tf::new(Poly::zero(), Poly::constant(1.0), self.ts);
        }
        let zs = self.zeros()?;
        let mut ps = self.poles()?;
        let mut num = self.num.clone();
        let mut den = self.den.clone();
        for z in zs.iter().filter(|z| z.im >= 0.0) {
            let hit = ps
                .iter()
                .enumerate()
                .filter(|(_, p)| p.im >= 0.0)
                .map(|(i, p)| (i, (p - z).norm()))
                .filter(|(i, d)| *d <= tol * ps[*i].norm().max(1.0))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, _)) = hit {
                let p = ps[i];
                // Cancel the real factor of the pair, at the average location.
                let mut c = (p + z) * 0.5;
                if z.im == 0.0 || p.im == 0.0 || c.im.abs() <= tol * c.norm().max(1.0) {
                    c.im = 0.0;
                }
                let f = real_factor(c);
                num = num.div_rem(&f)?.0;
                den = den.div_rem(&f)?.0;
                ps.remove(i);
                if c.im != 0.0
                    && let Some(j) = ps
                        .iter()
                        .position(|q| (q - p.conj()).norm() <= 1e-9 * p.norm().max(1.0))
                {
                    ps.remove(j);
                }
            }
        }
        Tf::new(num, den, self.ts)
    }

    /// The q⁻¹ difference-equation coefficients (b, a), a₀ = 1, both of length deg D + 1:
    /// y_k = Σⱼ bⱼ u_{k−j} − Σ_{j≥1} aⱼ y_{k−j}. Errors when improper.
    pub fn difference_equation(&self) -> Result<(Vec<f64>, Vec<f64>), ControlError> {
        if !self.is_proper() {
            return Err(ControlError::Improper {
                what: "transfer function",
                num: self.num.degree(),
                den: self.den.degree(),
            });
        }
        let n = self.den.degree();
        Ok((self.num.to_q_inv(n), self.den.to_q_inv(n)))
    }

    /// Response to the input sequence `u` from rest (zero initial state).
    pub fn simulate(&self, u: &[f64]) -> Result<Vec<f64>, ControlError> {
        let (b, a) = self.difference_equation()?;
        let n = a.len();
        let mut y = vec![0.0; u.len()];
        for k in 0..u.len() {
            let mut acc = 0.0;
            for j in 0..n.min(k + 1) {
                acc += b[j] * u[k - j];
                if j > 0 {
                    acc -= a[j] * y[k - j];
                }
            }
            y[k] = acc;
        }
        Ok(y)
    }

    /// Unit-step response, `n` samples.
    pub fn step(&self, n: usize) -> Result<Vec<f64>, ControlError> {
        self.simulate(&vec![1.0; n])
    }

    /// Impulse response (Kronecker δ at k = 0), `n` samples.
    pub fn impulse(&self, n: usize) -> Result<Vec<f64>, ControlError> {
        let mut u = vec![0.0; n];
        if n > 0 {
            u[0] = 1.0;
        }
        self.simulate(&u)
    }

    /// The first `n` coefficients hₖ of the expansion G(z) = Σ hₖ z⁻ᵏ (proper G), by long
    /// division of N by D in descending powers — an independent route to the impulse response.
    pub fn series_expansion(&self, n: usize) -> Result<Vec<f64>, ControlError> {
        if !self.is_proper() {
            return Err(ControlError::Improper {
                what: "transfer function",
                num: self.num.degree(),
                den: self.den.degree(),
            });
        }
        let dd = self.den.degree();
        // Remainder as descending coefficients aligned with zᵈᵈ.
        let mut r: Vec<f64> = (0..=dd).map(|i| self.num.coeff(dd - i)).collect();
        let d: Vec<f64> = (0..=dd).map(|i| self.den.coeff(dd - i)).collect();
        let mut h = Vec::with_capacity(n);
        for _ in 0..n {
            let c = r[0] / d[0];
            h.push(c);
            for i in 0..=dd {
                r[i] -= c * d[i];
            }
            r.rotate_left(1);
            r[dd] = 0.0;
        }
        Ok(h)
    }
}
