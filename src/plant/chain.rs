//! Reduced-coordinate dynamics of the planar pseudo-rigid-body chain.
//!
//! Coordinates: relative joint angles q ∈ ℝᴺ (rad, base first) and absolute link angles
//! φⱼ = θ_b + Σ_{i≤j} qᵢ (θ_b the base orientation), i.e. φ = θ_b + T q with T the lower
//! triangular matrix of ones. In the bending plane x points forward (horizontal) and y up;
//! gravity is −g ŷ.
//!
//! Link j (mass mⱼ, inertia Iⱼ about its centre of mass) hangs from joint j, its centre of
//! mass cⱼ along the link; joint j+1 sits h further. With Sⱼ = Σ_{k>j} m_k (mass outboard)
//! and ρⱼ = mⱼcⱼ + h·Sⱼ, the Lagrangian gives, in absolute angles,
//!
//! ```text
//! M^φ_jl = h·ρ_max(j,l)·cos(φⱼ − φ_l)  (j ≠ l),   M^φ_jj = mⱼcⱼ² + h²Sⱼ + Iⱼ,
//! Coriolis_j = Σ_{l≠j} h·ρ_max(j,l)·sin(φⱼ − φ_l)·φ̇_l²,
//! V_g = g·Σⱼ ρⱼ sin φⱼ,   G_j = g·ρⱼ·cos φⱼ,
//! ```
//!
//! and in joint coordinates M(q) = Tᵀ M^φ T, generalised forces Tᵀ Q^φ (suffix sums). Joint
//! torques τᵢ = −kᵢ(qᵢ − q0ᵢ) − cᵢq̇ᵢ + g_u·p (p the actuation input) act on q directly. Dry
//! friction (bound Fᵢ per joint) is a velocity-level constraint solved with
//! [`super::friction`]. PyBullet's default link damping adds, on every link, the force
//! −m·v·(c₁ + c₁‖v‖) at the centre of mass and the torque −I·ω·(c₂ + c₂|ω|).

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::finger::{FingerDef, FingerError, LastLink, TipInertia};

/// PyBullet's default URDF collision margin (sim units), which enters the inertia it computes
/// for links made of several shapes.
const PYBULLET_MARGIN: f64 = 0.001;

/// Physical constants of one chain, precomputed from a [`FingerDef`].
#[derive(Debug, Clone)]
pub struct Chain {
    /// Number of joints N.
    pub n: usize,
    /// Joint spacing h (sim units).
    pub h: f64,
    /// Base orientation θ_b (rad from horizontal).
    pub base_angle: f64,
    /// Gravity (sim units).
    pub gravity: f64,
    /// Link masses (tip merged into the last one), kg.
    pub mass: Vec<f64>,
    /// Centre-of-mass offsets cⱼ from joint j along link j.
    pub com: Vec<f64>,
    /// Link inertias about their centres of mass.
    pub inertia: Vec<f64>,
    /// Length of the last link from joint N to the tip point.
    pub last_len: f64,
    /// ρⱼ = mⱼcⱼ + h·Sⱼ.
    pub rho: Vec<f64>,
    /// Diagonal of M^φ: mⱼcⱼ² + h²Sⱼ + Iⱼ.
    pub mdiag: Vec<f64>,
    /// Spring stiffness per joint.
    pub stiffness: Vec<f64>,
    /// Spring neutral angle per joint.
    pub neutral: Vec<f64>,
    /// Coulomb friction bound per joint.
    pub friction: Vec<f64>,
    /// Viscous damping per joint.
    pub viscous: Vec<f64>,
    /// Joint velocity clamp (rad/s).
    pub velocity_limit: f64,
    /// Actuation torque per unit input.
    pub gain: f64,
    /// PyBullet link damping coefficients (c₁, c₂), or zero when disabled.
    pub link_damping: (f64, f64),
    /// External tip force [forward, up].
    pub tip_force: [f64; 2],
    /// ΔR: segment length l.
    pub bend_l: f64,
    /// ΔR: neutral-axis offset d.
    pub bend_d: f64,
    /// cm per simulation length unit (100 / X).
    pub cm_per_unit: f64,
}

/// Scratch buffers of one dynamics evaluation (kept to avoid allocation in the step loop).
#[derive(Debug, Clone)]
pub struct Workspace {
    /// cos φⱼ.
    pub cos: Vec<f64>,
    /// sin φⱼ.
    pub sin: Vec<f64>,
    /// φ̇ⱼ.
    pub phid: Vec<f64>,
    /// M^φ then M(q), column-major N×N.
    pub m: Vec<f64>,
    /// Generalised forces in φ, then in q.
    pub f: Vec<f64>,
    /// Joint x-velocities (damping).
    pub px: Vec<f64>,
    /// Joint y-velocities (damping).
    pub py: Vec<f64>,
    /// Absolute angles φⱼ of the last [`Chain::angles`] call, whose cos/sin are cached.
    pub phi: Vec<f64>,
    /// Calls since cos/sin were last computed exactly (`usize::MAX`: cache empty).
    pub since_exact: usize,
}

impl Workspace {
    /// Buffers for a chain of `n` joints.
    pub fn new(n: usize) -> Self {
        Self {
            cos: vec![0.0; n],
            sin: vec![0.0; n],
            phid: vec![0.0; n],
            m: vec![0.0; n * n],
            f: vec![0.0; n],
            px: vec![0.0; n],
            py: vec![0.0; n],
            phi: vec![0.0; n],
            since_exact: usize::MAX,
        }
    }
}

/// Calls of [`Chain::angles`] between exact evaluations of cos/sin.
const EXACT_EVERY: usize = 16;
/// Largest angle change (rad) done by rotation; beyond it cos/sin are computed exactly.
const ROTATE_MAX: f64 = 0.25;

/// (sin d, cos d) for |d| ≤ 0.25 by their Taylor series to d¹¹ and d¹² (truncation
/// below 1e-17).
#[inline]
fn sin_cos_small(d: f64) -> (f64, f64) {
    let d2 = d * d;
    let s = d
        * (1.0
            + d2 * (-1.0 / 6.0
                + d2 * (1.0 / 120.0
                    + d2 * (-1.0 / 5040.0 + d2 * (1.0 / 362_880.0 + d2 * (-1.0 / 39_916_800.0))))));
    let c = 1.0
        + d2 * (-0.5
            + d2 * (1.0 / 24.0
                + d2 * (-1.0 / 720.0
                    + d2 * (1.0 / 40_320.0
                        + d2 * (-1.0 / 3_628_800.0 + d2 * (1.0 / 479_001_600.0))))));
    (s, c)
}

/// Smooth thesis bending of one joint: sᵢ = θ(l / tan(θ/2) + d) − 2l, by its series
/// θd − lθ²/6 − lθ⁴/360 for |θ| < 1e-4 (the two agree to ~1e-29 there).
pub fn segment_bend(theta: f64, l: f64, d: f64) -> f64 {
    if theta.abs() < 1e-4 {
        let t2 = theta * theta;
        theta * d - l * t2 / 6.0 - l * t2 * t2 / 360.0
    } else {
        theta * (l / (theta / 2.0).tan() + d) - 2.0 * l
    }
}

impl Chain {
    /// Precompute the chain of a validated finger definition.
    pub fn new(def: &FingerDef) -> Result<Self, FingerError> {
        def.validate("<finger>")?;
        let n = def.links.count;
        let h = def.links.length;
        let t = def.links.thickness;
        let m = def.links.mass;
        let last_len = match def.links.last_link {
            LastLink::Half => h / 2.0,
            LastLink::Full => h,
        };
        let mut mass = vec![m; n];
        let mut com = vec![h / 2.0; n];
        let mut inertia = vec![m * (t * t + h * h) / 12.0; n];
        com[n - 1] = last_len / 2.0;
        inertia[n - 1] = m * (t * t + last_len * last_len) / 12.0;
        if def.tip.mass > 0.0 {
            // Merge the tip sphere (centred at the tip point) into the last link.
            let mt = def.tip.mass;
            let r = def.tip.radius;
            let (ml, cl, il) = (mass[n - 1], com[n - 1], inertia[n - 1]);
            let mm = ml + mt;
            let (cm, im) = match def.tip.inertia {
                TipInertia::Exact => {
                    let cm = (ml * cl + mt * last_len) / mm;
                    let it = 0.4 * mt * r * r;
                    (
                        cm,
                        il + ml * (cl - cm).powi(2) + it + mt * (last_len - cm).powi(2),
                    )
                }
                TipInertia::Pybullet => {
                    // PyBullet 3.2.7's merged link (read back with getDynamicsInfo): the centre
                    // of mass weighs the box at the link origin, and the inertia is that of a
                    // solid box filling the bounding box of both shapes, each side grown by
                    // twice the URDF collision margin (0.001).
                    let cm = mt * last_len / mm;
                    let ly = t.max(2.0 * r) + 2.0 * PYBULLET_MARGIN;
                    let lz = (last_len + r) - (last_len - r).min(0.0) + 2.0 * PYBULLET_MARGIN;
                    (cm, mm * (ly * ly + lz * lz) / 12.0)
                }
            };
            mass[n - 1] = mm;
            com[n - 1] = cm;
            inertia[n - 1] = im;
        }
        let mut rho = vec![0.0; n];
        let mut mdiag = vec![0.0; n];
        let mut outboard = 0.0;
        for j in (0..n).rev() {
            rho[j] = mass[j] * com[j] + h * outboard;
            mdiag[j] = mass[j] * com[j] * com[j] + h * h * outboard + inertia[j];
            outboard += mass[j];
        }
        let env = &def.environment;
        let link_damping = if env.link_damping {
            (env.linear_damping, env.angular_damping)
        } else {
            (0.0, 0.0)
        };
        Ok(Self {
            n,
            h,
            base_angle: env.orientation.radians().unwrap_or(0.0),
            gravity: env.gravity,
            mass,
            com,
            inertia,
            last_len,
            rho,
            mdiag,
            stiffness: def.joints.stiffness.expand(n),
            neutral: def.joints.neutral_angle.expand(n),
            friction: def.joints.friction.expand(n),
            viscous: def.joints.viscous_damping.expand(n),
            velocity_limit: def.joints.velocity_limit,
            gain: def.actuation.gain,
            link_damping,
            tip_force: env.tip_force,
            bend_l: h,
            bend_d: def.neutral_axis_offset(),
            cm_per_unit: 100.0 / def.world_scale,
        })
    }

    /// Fill `ws.cos`, `ws.sin` with the absolute link angles of `q`.
    ///
    /// Successive calls move the angles little (one sub-step), so the cached cos/sin are
    /// rotated by the change d (sin d, cos d from their Taylor series) instead of calling
    /// the library functions; every 16th call, or after a change above 0.25 rad, they are
    /// computed exactly, which bounds the accumulated rounding to ~1e-15.
    #[inline]
    pub fn angles(&self, q: &[f64], ws: &mut Workspace) {
        let n = self.n;
        let mut phi = self.base_angle;
        let mut rotate = ws.since_exact < EXACT_EVERY;
        if rotate {
            for j in 0..n {
                phi += q[j];
                if (phi - ws.phi[j]).abs() > ROTATE_MAX {
                    rotate = false;
                    break;
                }
            }
        }
        phi = self.base_angle;
        if rotate {
            for j in 0..n {
                phi += q[j];
                let (sd, cd) = sin_cos_small(phi - ws.phi[j]);
                let (s, c) = (ws.sin[j], ws.cos[j]);
                ws.sin[j] = s * cd + c * sd;
                ws.cos[j] = c * cd - s * sd;
                ws.phi[j] = phi;
            }
            ws.since_exact += 1;
        } else {
            for j in 0..n {
                phi += q[j];
                let (s, c) = phi.sin_cos();
                ws.sin[j] = s;
                ws.cos[j] = c;
                ws.phi[j] = phi;
            }
            ws.since_exact = 0;
        }
    }

    /// Joint-space mass matrix M(q) = Tᵀ M^φ T into `ws.m` (column-major, full symmetric);
    /// needs [`Chain::angles`] first.
    ///
    /// O(N²) without forming M^φ: with C_a = Σ_{j≥a} hρⱼ cos φⱼ, S_a = Σ_{j≥a} hρⱼ sin φⱼ and
    /// prefix sums Pc_k = Σ_{l<k} cos φ_l, Ps_k = Σ_{l<k} sin φ_l,
    /// M_aa = M_{a+1,a+1} + M^φ_aa + 2(cos φ_a C_{a+1} + sin φ_a S_{a+1}) and, for b < a,
    /// M_ab = M_aa + C_a (Pc_a − Pc_b) + S_a (Ps_a − Ps_b).
    pub fn mass_matrix(&self, ws: &mut Workspace) {
        let n = self.n;
        let h = self.h;
        let (cos, sin) = (&ws.cos[..n], &ws.sin[..n]);
        let (cs, ss) = (&mut ws.px[..n], &mut ws.py[..n]);
        // cs[a] = C_a, ss[a] = S_a (suffix sums).
        let (mut c_acc, mut s_acc) = (0.0, 0.0);
        for a in (0..n).rev() {
            let hr = h * self.rho[a];
            c_acc += hr * cos[a];
            s_acc += hr * sin[a];
            cs[a] = c_acc;
            ss[a] = s_acc;
        }
        let m = &mut ws.m[..n * n];
        let mut d_next = 0.0;
        for a in (0..n).rev() {
            let (cn, sn) = if a + 1 < n {
                (cs[a + 1], ss[a + 1])
            } else {
                (0.0, 0.0)
            };
            let d = d_next + self.mdiag[a] + 2.0 * (cos[a] * cn + sin[a] * sn);
            m[a + a * n] = d;
            d_next = d;
        }
        for a in 1..n {
            let (ca, sa, maa) = (cs[a], ss[a], m[a + a * n]);
            // Walk b downwards from a−1 accumulating Σ_{l=b}^{a−1} cos, sin.
            let (mut pc, mut ps) = (0.0, 0.0);
            for b in (0..a).rev() {
                pc += cos[b];
                ps += sin[b];
                let v = maa + ca * pc + sa * ps;
                m[a + b * n] = v;
                m[b + a * n] = v;
            }
        }
    }

    /// Explicit generalised forces in joint space at (q, q̇) with actuation torque `tau_u`
    /// at every joint, excluding springs, viscous damping and friction (treated by the
    /// integrator): −Coriolis − gravity + link damping + tip force + g_u·p. Result in `ws.f`;
    /// needs [`Chain::angles`] first.
    ///
    /// The Coriolis sum is O(N) by splitting l > j (weight hρ_l) from l < j (weight hρⱼ):
    /// Σ_{l≠j} hρ_max(j,l) sin(φⱼ − φ_l) φ̇_l² with sin(φⱼ − φ_l) = sⱼc_l − cⱼs_l.
    pub fn explicit_forces(&self, qd: &[f64], tau_u: f64, ws: &mut Workspace) {
        let n = self.n;
        let h = self.h;
        let mut w = 0.0;
        for (p, &v) in ws.phid[..n].iter_mut().zip(&qd[..n]) {
            w += v;
            *p = w;
        }
        let (cos, sin, phid, f) = (&ws.cos[..n], &ws.sin[..n], &ws.phid[..n], &mut ws.f[..n]);
        // Gravity and the l < j part of Coriolis (prefix sums), then the l > j part (suffix).
        let (mut pc, mut ps) = (0.0, 0.0);
        for j in 0..n {
            let hr = h * self.rho[j];
            f[j] = -self.gravity * self.rho[j] * cos[j] - hr * (sin[j] * pc - cos[j] * ps);
            let w2 = phid[j] * phid[j];
            pc += w2 * cos[j];
            ps += w2 * sin[j];
        }
        let (mut sc, mut sss) = (0.0, 0.0);
        for j in (0..n).rev() {
            f[j] -= sin[j] * sc - cos[j] * sss;
            let hw2 = h * self.rho[j] * phid[j] * phid[j];
            sc += hw2 * cos[j];
            sss += hw2 * sin[j];
        }
        let (c1, c2) = self.link_damping;
        if c1 > 0.0 || c2 > 0.0 {
            // Joint velocities P_k = Σ_{j<k} h φ̇ⱼ e⊥(φⱼ) forward, centre-of-mass velocities
            // v_k = P_k + c_k φ̇_k e⊥(φ_k), then the damping forces back to the joints:
            // Q_j = e⊥(φⱼ)·(cⱼF_j + h Σ_{k>j} F_k) + τ_j, with e⊥ = (−sin, cos).
            let (px, py) = (&mut ws.px[..n], &mut ws.py[..n]);
            let (mut vx, mut vy) = (0.0, 0.0);
            for k in 0..n {
                px[k] = vx;
                py[k] = vy;
                vx -= h * phid[k] * sin[k];
                vy += h * phid[k] * cos[k];
            }
            let (mut fx_out, mut fy_out) = (0.0, 0.0);
            for j in (0..n).rev() {
                let (ex, ey) = (-sin[j], cos[j]);
                let cw = self.com[j] * phid[j];
                let vx = px[j] + cw * ex;
                let vy = py[j] + cw * ey;
                let speed = (vx * vx + vy * vy).sqrt();
                let k = -self.mass[j] * (c1 + c1 * speed);
                let (fx, fy) = (k * vx, k * vy);
                let om = phid[j];
                let torque = -self.inertia[j] * om * (c2 + c2 * om.abs());
                f[j] += ex * (self.com[j] * fx + h * fx_out)
                    + ey * (self.com[j] * fy + h * fy_out)
                    + torque;
                fx_out += fx;
                fy_out += fy;
            }
        }
        let [tfx, tfy] = self.tip_force;
        if tfx != 0.0 || tfy != 0.0 {
            for j in 0..n {
                let len = if j + 1 == n { self.last_len } else { h };
                f[j] += len * (-sin[j] * tfx + cos[j] * tfy);
            }
        }
        // To joint space: suffix sums, then the actuation torque at every joint.
        let mut acc = 0.0;
        for fj in f.iter_mut().rev() {
            acc += *fj;
            *fj = acc + tau_u;
        }
    }

    /// ΔR in cm of joint angles `q` (thesis formula, docs/architecture.md §3).
    pub fn delta_r(&self, q: &[f64]) -> f64 {
        q.iter()
            .map(|&th| segment_bend(th, self.bend_l, self.bend_d))
            .sum::<f64>()
            * self.cm_per_unit
    }

    /// Tip position `[forward, up]` in cm, measured from the centre of the base face.
    pub fn tip_position(&self, q: &[f64]) -> [f64; 2] {
        let mut phi = self.base_angle;
        let (s0, c0) = phi.sin_cos();
        let mut x = 0.5 * self.h * c0;
        let mut y = 0.5 * self.h * s0;
        for (j, qj) in q.iter().enumerate() {
            phi += qj;
            let len = if j + 1 == self.n {
                self.last_len
            } else {
                self.h
            };
            let (s, c) = phi.sin_cos();
            x += len * c;
            y += len * s;
        }
        [x * self.cm_per_unit, y * self.cm_per_unit]
    }

    /// Total mechanical energy (sim units) at (q, q̇) with actuation torque `tau_u`
    /// (constant): ½q̇ᵀMq̇ + ½Σk(q−q0)² + gΣρⱼ sin φⱼ − τ_u Σq − F·p_tip.
    pub fn energy(&self, q: &[f64], qd: &[f64], tau_u: f64, ws: &mut Workspace) -> f64 {
        let n = self.n;
        self.angles(q, ws);
        self.mass_matrix(ws);
        let mut kin = 0.0;
        for a in 0..n {
            for b in 0..n {
                kin += qd[a] * ws.m[a + b * n] * qd[b];
            }
        }
        let mut pot = 0.0;
        for j in 0..n {
            let dq = q[j] - self.neutral[j];
            pot += 0.5 * self.stiffness[j] * dq * dq + self.gravity * self.rho[j] * ws.sin[j]
                - tau_u * q[j];
        }
        let tip = self.tip_position(q);
        let s = 1.0 / self.cm_per_unit;
        pot -= self.tip_force[0] * tip[0] * s + self.tip_force[1] * tip[1] * s;
        0.5 * kin + pot
    }

    /// Static residual R(q) = K(q − q0) + Tᵀ(G − Q_tip) − τ_u·1 and its Jacobian (the
    /// effective stiffness K + Tᵀ diag(−gρⱼ sin φⱼ + L_j e(φⱼ)·F) T).
    fn static_residual(&self, q: &[f64], tau_u: f64, r: &mut DVector<f64>, jac: &mut DMatrix<f64>) {
        let n = self.n;
        let mut phi = self.base_angle;
        let mut diag = vec![0.0; n];
        let mut gphi = vec![0.0; n];
        let [fx, fy] = self.tip_force;
        for j in 0..n {
            phi += q[j];
            let (s, c) = phi.sin_cos();
            let len = if j + 1 == n { self.last_len } else { self.h };
            gphi[j] = self.gravity * self.rho[j] * c - len * (-s * fx + c * fy);
            diag[j] = -self.gravity * self.rho[j] * s + len * (c * fx + s * fy);
        }
        // suffix sums
        for j in (0..n - 1).rev() {
            gphi[j] += gphi[j + 1];
        }
        let mut suffix_diag = diag.clone();
        for j in (0..n - 1).rev() {
            suffix_diag[j] += suffix_diag[j + 1];
        }
        for a in 0..n {
            r[a] = self.stiffness[a] * (q[a] - self.neutral[a]) + gphi[a] - tau_u;
            for b in 0..n {
                jac[(a, b)] = suffix_diag[a.max(b)];
            }
            jac[(a, a)] += self.stiffness[a];
        }
    }

    /// Frictionless static equilibrium q* at constant actuation input `u` (Newton with
    /// backtracking; at most 100 iterations).
    pub fn equilibrium(&self, u: f64) -> Result<Vec<f64>, FingerError> {
        let n = self.n;
        let tau = self.gain * u;
        let mut q: Vec<f64> = (0..n)
            .map(|i| self.neutral[i] + tau / self.stiffness[i])
            .collect();
        let mut r = DVector::zeros(n);
        let mut jac = DMatrix::zeros(n, n);
        let mut trial = vec![0.0; n];
        let mut r_trial = DVector::zeros(n);
        let mut j_trial = DMatrix::zeros(n, n);
        let scale = self.stiffness.iter().cloned().fold(0.0, f64::max) * (1.0 + tau.abs());
        for _ in 0..100 {
            self.static_residual(&q, tau, &mut r, &mut jac);
            let norm = r.norm();
            if norm <= 1e-13 * scale {
                return Ok(q);
            }
            let step = jac.clone().lu().solve(&r).ok_or_else(|| {
                FingerError::Numerics("singular stiffness in the static solve".into())
            })?;
            let mut alpha = 1.0;
            loop {
                for i in 0..n {
                    trial[i] = q[i] - alpha * step[i];
                }
                self.static_residual(&trial, tau, &mut r_trial, &mut j_trial);
                if r_trial.norm() < norm || alpha < 1e-6 {
                    break;
                }
                alpha *= 0.5;
            }
            q.copy_from_slice(&trial);
        }
        Err(FingerError::Numerics(format!(
            "no static equilibrium found at u = {u} (the finger may buckle under gravity)"
        )))
    }

    /// Mass matrix M(q) as a nalgebra matrix.
    pub fn mass_matrix_at(&self, q: &[f64]) -> DMatrix<f64> {
        let mut ws = Workspace::new(self.n);
        self.angles(q, &mut ws);
        self.mass_matrix(&mut ws);
        DMatrix::from_column_slice(self.n, self.n, &ws.m)
    }

    /// Small-angle modal frequencies (Hz, ascending) about the static equilibrium at `u`:
    /// square roots of the eigenvalues of M⁻¹K_eff, K_eff the stiffness including gravity and
    /// tip force, by the symmetric form L⁻¹K_eff L⁻ᵀ with M = LLᵀ.
    pub fn modal_frequencies_hz(&self, u: f64) -> Result<Vec<f64>, FingerError> {
        let n = self.n;
        let q = self.equilibrium(u)?;
        let mut r = DVector::zeros(n);
        let mut k = DMatrix::zeros(n, n);
        self.static_residual(&q, self.gain * u, &mut r, &mut k);
        let m = self.mass_matrix_at(&q);
        let chol = m
            .cholesky()
            .ok_or_else(|| FingerError::Numerics("mass matrix not positive definite".into()))?;
        let l = chol.l();
        let linv = l
            .clone()
            .try_inverse()
            .ok_or_else(|| FingerError::Numerics("mass matrix factor not invertible".into()))?;
        let sym = &linv * k * linv.transpose();
        let sym = (&sym + sym.transpose()) * 0.5;
        let eig = SymmetricEigen::new(sym);
        let mut f: Vec<f64> = eig
            .eigenvalues
            .iter()
            .map(|&lam| lam.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
            .collect();
        f.sort_by(f64::total_cmp);
        if eig.eigenvalues.iter().any(|&lam| lam <= 0.0) {
            return Err(FingerError::Numerics(format!(
                "the equilibrium at u = {u} is unstable (a non-positive stiffness eigenvalue)"
            )));
        }
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn chain() -> Chain {
        let mut def = FingerDef::default_finger();
        def.set("tip.mass", "0.003").unwrap();
        def.set("environment.orientation", "20.0").unwrap();
        Chain::new(&def).unwrap()
    }

    /// Kinetic energy from the link velocities directly: ½Σ m|v_com|² + ½Σ I ω².
    fn kinetic_from_links(c: &Chain, q: &[f64], qd: &[f64]) -> f64 {
        let (mut phi, mut w) = (c.base_angle, 0.0);
        let (mut jx, mut jy) = (0.0, 0.0); // joint velocity
        let mut t = 0.0;
        for j in 0..c.n {
            phi += q[j];
            w += qd[j];
            let (s, co) = phi.sin_cos();
            let vx = jx - c.com[j] * w * s;
            let vy = jy + c.com[j] * w * co;
            t += 0.5 * c.mass[j] * (vx * vx + vy * vy) + 0.5 * c.inertia[j] * w * w;
            jx -= c.h * w * s;
            jy += c.h * w * co;
        }
        t
    }

    #[test]
    fn mass_matrix_reproduces_the_kinetic_energy_of_the_links() {
        let c = chain();
        let mut ws = Workspace::new(c.n);
        for trial in 0..20 {
            let q: Vec<f64> = (0..c.n)
                .map(|i| ((i * 13 + trial * 7) % 11) as f64 * 0.07 - 0.3)
                .collect();
            let qd: Vec<f64> = (0..c.n)
                .map(|i| ((i * 5 + trial * 3) % 7) as f64 * 0.9 - 2.5)
                .collect();
            c.angles(&q, &mut ws);
            c.mass_matrix(&mut ws);
            let n = c.n;
            let mut t = 0.0;
            for a in 0..n {
                for b in 0..n {
                    t += 0.5 * qd[a] * ws.m[a + b * n] * qd[b];
                    assert_eq!(ws.m[a + b * n], ws.m[b + a * n], "symmetric");
                }
            }
            let t_ref = kinetic_from_links(&c, &q, &qd);
            assert!(
                (t - t_ref).abs() < 1e-12 * t_ref.max(1e-12),
                "{t} vs {t_ref}"
            );
        }
    }

    #[test]
    fn gravity_and_tip_force_are_the_gradient_of_their_potential() {
        let mut def = FingerDef::default_finger();
        def.set("environment.tip_force", "[0.3, -0.7]").unwrap();
        let c = Chain::new(&def).unwrap();
        let mut ws = Workspace::new(c.n);
        let q: Vec<f64> = (0..c.n).map(|i| 0.05 * i as f64 - 0.2).collect();
        let zero = vec![0.0; c.n];
        c.angles(&q, &mut ws);
        c.explicit_forces(&zero, 0.0, &mut ws);
        let f = ws.f.clone();
        // E at rest with u = 0 is the spring + gravity + tip-force potential; its gradient
        // minus the spring part must equal −(explicit forces).
        for i in 0..c.n {
            let eps = 1e-6;
            let mut qp = q.clone();
            qp[i] += eps;
            let mut qm = q.clone();
            qm[i] -= eps;
            let dv = (c.energy(&qp, &zero, 0.0, &mut ws) - c.energy(&qm, &zero, 0.0, &mut ws))
                / (2.0 * eps);
            let spring = c.stiffness[i] * (q[i] - c.neutral[i]);
            assert!(
                (dv - spring + f[i]).abs() < 1e-7,
                "joint {i}: {dv} {spring} {}",
                f[i]
            );
        }
    }

    #[test]
    fn rotated_angle_cache_stays_within_round_off_of_exact_sin_cos() {
        let c = chain();
        let mut ws = Workspace::new(c.n);
        let mut q = vec![0.1; c.n];
        for step in 0..1000 {
            for (i, qi) in q.iter_mut().enumerate() {
                *qi += 0.01 * ((step * (i + 3)) as f64 * 0.37).sin();
            }
            c.angles(&q, &mut ws);
            let mut phi = c.base_angle;
            for j in 0..c.n {
                phi += q[j];
                assert!(
                    (ws.sin[j] - phi.sin()).abs() < 1e-14,
                    "step {step} joint {j}"
                );
                assert!(
                    (ws.cos[j] - phi.cos()).abs() < 1e-14,
                    "step {step} joint {j}"
                );
            }
        }
        // A large jump falls back to the exact functions.
        q.iter_mut().for_each(|x| *x += 1.0);
        c.angles(&q, &mut ws);
        assert_eq!(ws.since_exact, 0);
    }

    #[test]
    fn bending_series_and_closed_form_agree_at_the_switch() {
        let (l, d): (f64, f64) = (0.2, 0.17);
        for th in [1e-4f64 * (1.0 - 1e-12), -1e-4 * (1.0 - 1e-12)] {
            let closed = th * (l / (th / 2.0).tan() + d) - 2.0 * l;
            assert!((segment_bend(th, l, d) - closed).abs() < 1e-15);
        }
        assert_eq!(segment_bend(0.0, l, d), 0.0);
    }

    #[test]
    fn static_equilibrium_balances_springs_against_input_and_gravity() {
        let c = chain();
        let q = c.equilibrium(27.5).unwrap();
        let mut r = DVector::zeros(c.n);
        let mut j = DMatrix::zeros(c.n, c.n);
        c.static_residual(&q, c.gain * 27.5, &mut r, &mut j);
        assert!(r.norm() < 1e-9, "{}", r.norm());
        // Gravity pulls a horizontal finger down: less bending than u/k alone.
        let flat = Chain::new(&FingerDef::default_finger()).unwrap();
        let qf = flat.equilibrium(27.5).unwrap();
        assert!(qf.iter().sum::<f64>() < 10.0 * 27.5 / 168.8);
    }
}
