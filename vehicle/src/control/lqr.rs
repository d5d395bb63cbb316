//! `lqr`: the rig vendor's style of controller (Quanser's 3-DOF helicopter LQR with integral
//! states on elevation and travel), an extra reference beside the paper's comparison.
//!
//! Unlike every other controller here it is **model-based**: it is linearised about hover
//! (ε = 0, θ = 0, u1 = −G/L_a) using the *nominal* parameters of Table 1, which it is allowed
//! to know (the vendor designs with them). It does not use the decoupling autopilot: one
//! state feedback u = −K (x − x_ref) drives both inputs, with
//!
//! x = [ε, θ, ψ, ε̇, θ̇, ψ̇, ∫e_ε, ∫e_ψ],   u = [Δu1, u2],   u1 = −G/L_a + Δu1,
//!
//! K from the discrete-time algebraic Riccati equation of the zero-order-hold model at the
//! control period, solved in code by the structure-preserving doubling algorithm.

use super::autopilot::{AutopilotConfig, clamp_rotors, rotor_forces};
use super::spec::{self, Spec};
use super::{Controller, ELEVATION, Fault, Limits, Observation, Output, PITCH, RefPoint};
use super::{Reference, TRAVEL};
use crate::{axes, gain};
use heli_sim::HeliParams;
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Number of states: ε, θ, ψ, ε̇, θ̇, ψ̇, ∫e_ε, ∫e_ψ.
pub const N: usize = 8;
/// Number of inputs: Δu1, u2.
pub const M: usize = 2;
/// State matrix.
pub type Mat = SMatrix<f64, N, N>;
/// Input matrix.
pub type InputMat = SMatrix<f64, N, M>;
/// Feedback gain u = −K x.
pub type Gain = SMatrix<f64, M, N>;

/// Settings of the `lqr` controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrConfig {
    /// Diagonal of Q for [ε (1/rad²), θ (1/rad²), ψ (1/rad²), ε̇, θ̇, ψ̇ (s²/rad²),
    /// ∫e_ε, ∫e_ψ (1/(rad·s)²)], all > 0 (so that the Riccati solution exists and is unique).
    pub q: [f64; N],
    /// Diagonal of R for [Δu1, u2], 1/N², > 0. Only Q/R matters: the tuner keeps R[0] fixed.
    pub r: [f64; M],
    /// Control period the gains are designed for, s (Table 2: 100 Hz). A run at another
    /// period re-solves the Riccati equation once for it.
    pub period: f64,
    /// Bound on each integral state |∫e dt|, rad·s.
    pub integral_limit: f64,
    /// Limit on the implicit pitch reference |θ_ref|, rad (the autopilot's `pitch_limit`
    /// applies too, whichever is smaller). The design is linear about θ = 0: at θ = 1.2 rad
    /// the lift cos θ u1 has dropped to 36 % and the gains no longer describe the plant
    /// (measured on the nominal steps: ζ_e 0.35 at 0.6 rad, 0.88 at 1.2 rad). Default 0.6,
    /// about the rig's pitch stops (±32°).
    pub pitch_limit: f64,
    /// The nominal model the LQR is designed on: Table 1 (`HeliParams::default`) unless a
    /// gains file gives another `[lqr.model]`; written to a file only when it differs, so the
    /// checked-in gains do not repeat Table 1.
    #[serde(skip_serializing_if = "is_table1")]
    pub model: HeliParams,
}

fn is_table1(model: &HeliParams) -> bool {
    *model == HeliParams::default()
}

impl Default for LqrConfig {
    /// Bryson's rule for a first tuning (Q_ii = 1/x_max², R_jj = 1/u_max²) with acceptable
    /// excursions ε 0.05 rad, θ 0.3 rad, ψ 0.2 rad, ε̇ 0.5 rad/s, θ̇ 2 rad/s, ∫e_ε 0.02 rad·s,
    /// Δu1 5 N; then the travel weights from a coarse sweep on the nominal steps (ψ̇ 0.125
    /// rad/s, ∫e_ψ 0.03 rad·s, u2 3.2 N): Bryson's first guess (ψ̇ 0.5, ∫e_ψ 0.1, u2 1) left a
    /// slow integral tail of 2 mrad at 10 s and 40 % more ζ_e.
    fn default() -> Self {
        Self {
            q: DEFAULT_Q,
            r: DEFAULT_R,
            period: 0.01,
            integral_limit: 2.0,
            pitch_limit: 0.6,
            model: HeliParams::default(),
        }
    }
}

/// Bryson's Q of [`LqrConfig::default`], the centre of each weight's search range.
const DEFAULT_Q: [f64; N] = [400.0, 11.0, 25.0, 4.0, 0.25, 64.0, 2500.0, 1000.0];
/// Bryson's R of [`LqrConfig::default`].
const DEFAULT_R: [f64; M] = [0.04, 0.1];

/// A Q weight's row: PARAM `LQR_Q_<suffix>`, searched under `q.<name>` over eight decades
/// around Bryson's default.
macro_rules! q_row {
    ($i:literal, $suffix:literal, $name:literal, $what:literal) => {
        gain!(q[$i], "", Positive, concat!("Q weight on ", $what))
            .param(concat!("Q_", $suffix), 1e-6, 1e9)
            .search_as(
                concat!("q.", $name),
                DEFAULT_Q[$i] * 1e-4,
                DEFAULT_Q[$i] * 1e4,
            )
    };
}

impl LqrConfig {
    /// The spec rows (control::spec): PARAM `LQR_<suffix>`; the tuner searches the eight Q
    /// weights and R[1] (u2), log-scale, each over eight decades around Bryson's default
    /// (10⁻⁴ to 10⁴ times it); R[0] stays fixed because scaling Q and R together leaves K
    /// unchanged. The model and the Riccati solution are checked after the rows.
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        q_row!(0, "E", "eps", "elevation"),
        q_row!(1, "P", "theta", "pitch"),
        q_row!(2, "T", "psi", "travel"),
        q_row!(3, "DE", "eps_rate", "elevation rate"),
        q_row!(4, "DP", "theta_rate", "pitch rate"),
        q_row!(5, "DT", "psi_rate", "travel rate"),
        q_row!(6, "IE", "int_eps", "elevation error integral"),
        q_row!(7, "IT", "int_psi", "travel error integral"),
        gain!(r[0], "1/N^2", Positive, "R weight on the collective thrust").param("R_U1", 1e-6, 1e6),
        gain!(r[1], "1/N^2", Positive, "R weight on the differential thrust").param("R_U2", 1e-6, 1e6).search_as("r.u2", DEFAULT_R[1] * 1e-4, DEFAULT_R[1] * 1e4),
        gain!(period, "s", Positive, "control period the gains are designed for"),
        gain!(integral_limit, "rad.s", Positive, "bound on each integral state").param("ILIM", 1e-4, 100.0),
    ])
    .checked(Self::check);

    /// Check every gain by its spec row (Q, R, the period and the limit finite and
    /// positive), the model valid and not degenerate (a hover thrust of 0 makes travel
    /// uncontrollable), and that the Riccati equation solves.
    pub fn validate(&self) -> Result<(), String> {
        spec::validate(self)
    }

    fn check(&self) -> Result<(), String> {
        self.model
            .validate()
            .map_err(|m| format!("lqr.model: {m}"))?;
        if self.model.hover_thrust().abs() < 1e-6 {
            return Err(format!(
                "lqr.model: hover thrust −G/L_a = {} N leaves travel uncontrollable at hover",
                self.model.hover_thrust()
            ));
        }
        self.gain(self.period).map(|_| ())
    }

    /// The feedback gain for control period `dt`: K = (R + BᵀPB)⁻¹ BᵀPA with P the
    /// stabilising solution of the discrete Riccati equation of [`discrete_model`].
    ///
    /// The last design is kept per thread, keyed by the bits of everything it depends on
    /// (the model, Q, R and `dt`): validating a configuration and building its controller
    /// both ask for it, and a Monte Carlo study builds the same controller for every draw,
    /// so the equation is solved once per thread and configuration instead of twice per run
    /// (about 280,000 instructions each). The same bits in give the same bits out.
    pub fn gain(&self, dt: f64) -> Result<Gain, String> {
        thread_local! {
            static LAST: std::cell::RefCell<Option<(DesignKey, Result<Gain, String>)>> =
                const { std::cell::RefCell::new(None) };
        }
        let key = self.design_key(dt);
        if let Some(hit) = LAST.with_borrow(|last| {
            last.as_ref()
                .filter(|(k, _)| *k == key)
                .map(|(_, g)| g.clone())
        }) {
            return hit;
        }
        let gain = self.solve_gain(dt);
        LAST.set(Some((key, gain.clone())));
        gain
    }

    /// The bits of everything [`LqrConfig::gain`] depends on (destructured in full, so a new
    /// model parameter cannot be left out of the key).
    fn design_key(&self, dt: f64) -> DesignKey {
        let HeliParams {
            m_h,
            m_w,
            l_a,
            l_w,
            l_h,
            g,
            j_elevation,
            j_pitch,
            j_travel,
        } = self.model;
        let mut key = [0; KEY_LEN];
        let rest = [
            dt,
            m_h,
            m_w,
            l_a,
            l_w,
            l_h,
            g,
            j_elevation,
            j_pitch,
            j_travel,
        ];
        let values = self.q.iter().chain(&self.r).chain(&rest);
        for (k, v) in key.iter_mut().zip(values) {
            *k = v.to_bits();
        }
        key
    }

    /// [`LqrConfig::gain`], solved.
    fn solve_gain(&self, dt: f64) -> Result<Gain, String> {
        let (a, b) = discrete_model(&self.model, dt);
        let q = Mat::from_diagonal(&SVector::from(self.q));
        let r = SMatrix::<f64, M, M>::from_diagonal(&SVector::from(self.r));
        let p = solve_dare(&a, &b, &q, &r)?;
        let lhs = r + b.transpose() * p * b;
        let inv = lhs.try_inverse().ok_or("R + BᵀPB is singular")?;
        let k = inv * b.transpose() * p * a;
        let rho = (a - b * k)
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        if rho.is_nan() || rho >= 1.0 {
            return Err(format!(
                "the Riccati gain does not stabilise the model (|λ|max = {rho})"
            ));
        }
        Ok(k)
    }

    /// The `lqr` controller; `autopilot` supplies the signal limit, the rotor limits and the
    /// pitch limit used for the reported pitch reference.
    ///
    /// An invalid configuration (see [`Self::validate`], which callers run first) yields a
    /// controller that sends the safe output (rotors at 0 N) and reports
    /// [`Fault::NonFinite`] every tick rather than panicking.
    pub fn build(&self, autopilot: AutopilotConfig) -> Box<dyn Controller> {
        Box::new(Lqr::new(self.clone(), autopilot))
    }
}

axes!(tunable LqrConfig => LqrConfig::SPEC);

/// Length of a [`DesignKey`]: Q, R, the period and the nine model parameters.
const KEY_LEN: usize = N + M + 1 + 9;

/// The bits of what an LQR design depends on ([`LqrConfig::gain`]'s cache key).
type DesignKey = [u64; KEY_LEN];

/// The linearisation of eqs (1a)–(1c) about hover (ε = 0, θ = 0, u1 = −G/L_a), continuous
/// time, states [ε, θ, ψ, ε̇, θ̇, ψ̇] and inputs [Δu1, u2]:
/// ε̈ = (L_a/J_ε) Δu1 (∂(G cos ε)/∂ε = 0 at ε = 0), θ̈ = (L_h/J_θ) u2,
/// ψ̈ = (L_a u1_hover/J_ψ) θ.
pub fn hover_linearisation(p: &HeliParams) -> (SMatrix<f64, 6, 6>, SMatrix<f64, 6, M>) {
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    let mut b = SMatrix::<f64, 6, M>::zeros();
    for i in 0..3 {
        a[(i, i + 3)] = 1.0;
    }
    a[(5, 1)] = p.l_a * p.hover_thrust() / p.j_travel;
    b[(3, 0)] = p.l_a / p.j_elevation;
    b[(4, 1)] = p.l_h / p.j_pitch;
    (a, b)
}

/// The design model at period `dt`: the hover linearisation discretised exactly under a
/// zero-order hold (exp of the block matrix [[A, B], [0, 0]] dt), augmented with the
/// integral states as the controller computes them, z ← z + dt (x − x*) for ε and ψ.
pub fn discrete_model(p: &HeliParams, dt: f64) -> (Mat, InputMat) {
    let (ac, bc) = hover_linearisation(p);
    let mut block = Mat::zeros();
    block.fixed_view_mut::<6, 6>(0, 0).copy_from(&(ac * dt));
    block.fixed_view_mut::<6, M>(0, 6).copy_from(&(bc * dt));
    let e = block.exp();
    let mut a = Mat::identity();
    let mut b = InputMat::zeros();
    a.fixed_view_mut::<6, 6>(0, 0)
        .copy_from(&e.fixed_view::<6, 6>(0, 0));
    b.fixed_view_mut::<6, M>(0, 0)
        .copy_from(&e.fixed_view::<6, M>(0, 6));
    a[(6, ELEVATION)] = dt;
    a[(7, TRAVEL)] = dt;
    (a, b)
}

/// The stabilising solution P of the discrete algebraic Riccati equation
/// P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q, by the structure-preserving doubling algorithm
/// (quadratic convergence; Chu, Fan, Lin 2005):
/// A₀ = A, G₀ = B R⁻¹ Bᵀ, H₀ = Q; W = I + G H;
/// A ← A W⁻¹ A, G ← G + A W⁻¹ G Aᵀ, H ← H + Aᵀ H W⁻¹ A; H → P.
pub fn solve_dare(a: &Mat, b: &InputMat, q: &Mat, r: &SMatrix<f64, M, M>) -> Result<Mat, String> {
    let r_inv = r.try_inverse().ok_or("R is singular")?;
    let (mut ak, mut gk, mut hk) = (*a, b * r_inv * b.transpose(), *q);
    for _ in 0..100 {
        let w = Mat::identity() + gk * hk;
        let w_inv = w.try_inverse().ok_or("doubling step: I + GH is singular")?;
        let a_next = ak * w_inv * ak;
        let g_next = gk + ak * w_inv * gk * ak.transpose();
        let h_next = hk + ak.transpose() * hk * w_inv * ak;
        let change = (h_next - hk).norm();
        (ak, gk, hk) = (a_next, g_next, h_next);
        if !hk.iter().all(|v| v.is_finite()) {
            return Err("Riccati iteration diverged".into());
        }
        if change <= 1e-14 * hk.norm() {
            return Ok((hk + hk.transpose()) * 0.5);
        }
    }
    Err("Riccati iteration did not converge in 100 doubling steps".into())
}

/// The `lqr` controller.
#[derive(Debug, Clone)]
pub struct Lqr {
    cfg: LqrConfig,
    autopilot: AutopilotConfig,
    /// Gain and the period it was designed for; `None` when the design failed.
    gain: Option<(Gain, f64)>,
    /// ∫(ε − ε*) dt and ∫(ψ − ψ*) dt, rad·s.
    integral: [f64; 2],
    last_good: (f64, f64),
}

impl Lqr {
    /// Design the gains for `cfg.period` (once, here, not per tick).
    pub fn new(cfg: LqrConfig, autopilot: AutopilotConfig) -> Self {
        let gain = cfg.gain(cfg.period).ok().map(|k| (k, cfg.period));
        Self {
            cfg,
            autopilot,
            gain,
            integral: [0.0; 2],
            last_good: (0.0, 0.0),
        }
    }

    /// The feedback gain in use (for tests).
    #[cfg(test)]
    pub fn gain(&self) -> Option<&Gain> {
        self.gain.as_ref().map(|(k, _)| k)
    }

    /// Re-design once if the loop runs at another period than the gains were made for.
    fn ensure_period(&mut self, dt: f64) {
        if let Some((_, period)) = self.gain
            && dt.is_finite()
            && dt > 0.0
            && (dt - period).abs() > 1e-9 * period
            && let Ok(k) = self.cfg.gain(dt)
        {
            self.gain = Some((k, dt));
        }
    }

    /// The state deviation x − x_ref, x_ref = [ε*, 0, ψ*, ε̇*, 0, ψ̇*, 0, 0] (the reference
    /// velocities are used; no acceleration feed-forward).
    fn deviation(&self, obs: &Observation, r: &Reference) -> SVector<f64, N> {
        let (a, w) = (&obs.angles, &obs.rates);
        SVector::from([
            a[ELEVATION] - r.elevation.pos,
            a[PITCH],
            a[TRAVEL] - r.travel.pos,
            w[ELEVATION] - r.elevation.vel,
            w[PITCH],
            w[TRAVEL] - r.travel.vel,
            self.integral[0],
            self.integral[1],
        ])
    }

    /// The pitch the rest of the state asks for: writing the u2 row as
    /// u2 = −K_θ (θ − θ_ref) − K_θ̇ θ̇, θ_ref = −Σ_{j ∉ {θ, θ̇}} K_2j x̃_j / K_θ
    /// (the LQR's implicit pitch command), unlimited.
    fn pitch_reference(k: &Gain, dx: &SVector<f64, N>) -> f64 {
        let k_theta = k[(1, PITCH)];
        if k_theta.abs() < 1e-12 {
            return 0.0;
        }
        let rest: f64 = (0..N)
            .filter(|&j| j != PITCH && j != 3 + PITCH)
            .map(|j| k[(1, j)] * dx[j])
            .sum();
        -rest / k_theta
    }

    fn safe_output(&mut self, mut out: Output) -> Output {
        self.integral = [0.0; 2];
        (out.front, out.back) = self.last_good;
        (out.v1, out.v2, out.u2) = (0.0, 0.0, 0.0);
        out.fault = Some(Fault::NonFinite);
        out
    }
}

impl Controller for Lqr {
    /// u = −K (x − x_ref), u1 = −G/L_a + Δu1, with the u2 row applied as a pitch loop
    /// u2 = −K_θ (θ − sat θ_ref) − K_θ̇ θ̇ around the implicit pitch reference limited to
    /// ±`pitch_limit` (its own and the autopilot's θ* limit, the smaller; identical to the
    /// plain LQR inside it, and without it a 1 rad travel step asks for θ > 1.2 rad and the
    /// loop diverges).
    /// u1 and u2 are saturated at ±`signal_limit` (so |v1|, |v2| ≤ |u1| respect it too),
    /// then the rotor limits. Reported: v1 = cos θ u1 and v2 = cos ε sin θ u1 (eq. 2) of the
    /// applied u1, errors against ε*, ψ* and the limited θ_ref. Integral states by explicit
    /// Euler with conditional integration: a step is skipped when it would push a saturated
    /// u1, u2 or the limited θ_ref further beyond its limit.
    fn update(&mut self, obs: &Observation, reference: &Reference, dt: f64) -> Output {
        self.ensure_period(dt);
        let out = Output::default();
        let Some((k, _)) = self.gain else {
            return self.safe_output(out);
        };
        let theta = obs.angles[PITCH];
        let dx = self.deviation(obs, reference);
        let plim = self.autopilot.pitch_limit.min(self.cfg.pitch_limit);
        let theta_free = Self::pitch_reference(&k, &dx);
        let theta_ref = theta_free.clamp(-plim, plim);
        let du1 = -(k.row(0) * dx)[0];
        let u2 = -k[(1, PITCH)] * (theta - theta_ref) - k[(1, 3 + PITCH)] * obs.rates[PITCH];
        let hover = self.cfg.model.hover_thrust();
        let lim = self.autopilot.signal_limit;
        let cmd = [hover + du1, u2];
        let (f, b) = rotor_forces(cmd[0].clamp(-lim, lim), cmd[1].clamp(-lim, lim));
        let (lo, hi) = (self.autopilot.rotor_min, self.autopilot.rotor_max);
        let ((front, back), rotor_limits) = clamp_rotors(f, b, lo, hi);
        // Limits active on u1, u2 and θ_ref, reported by flags (never by comparing values
        // rebuilt from the rotor forces).
        let limits = [
            Limits::of_saturation(cmd[0], lim).union(rotor_limits[0]),
            Limits::of_saturation(cmd[1], lim).union(rotor_limits[1]),
            Limits::of_saturation(theta_free, plim),
        ];
        let applied = [front + back, front - back];
        let out = Output {
            front,
            back,
            v1: theta.cos() * applied[0],
            v2: obs.cos_elevation * theta.sin() * applied[0],
            u2: applied[1],
            pitch_ref: RefPoint {
                pos: theta_ref,
                vel: 0.0,
                acc: 0.0,
            },
            errors: [dx[0], theta - theta_ref, dx[2]],
            fault: None,
            limits,
        };
        let finite = [front, back, out.v1, out.v2, out.u2, theta_ref, cmd[0]];
        if !finite.iter().all(|v| v.is_finite()) {
            return self.safe_output(out);
        }
        self.last_good = (front, back);
        // Each integral state's effect on u1, u2 and θ_ref against the limits active on them.
        let lim_z = self.cfg.integral_limit;
        for (j, e) in [(0, dx[0]), (1, dx[2])] {
            let step = e * dt;
            let k_z = k[(1, 6 + j)] / k[(1, PITCH)];
            let effect = [-k[(0, 6 + j)] * step, -k[(1, 6 + j)] * step, -k_z * step];
            let pushes = (0..3).any(|i| limits[i].pushed_by(effect[i]));
            if !pushes && step.is_finite() {
                self.integral[j] = (self.integral[j] + step).clamp(-lim_z, lim_z);
            }
        }
        out
    }

    fn reset(&mut self) {
        self.integral = [0.0; 2];
    }

    /// Bumpless transfer: choose the two integral states so that u = [u1 − u1_hover, u2]
    /// of `last` (within the integral limit): solve K_z z = −u − K_x x̃ for z.
    fn handover(&mut self, last: &Output, obs: &Observation, reference: &Reference) {
        self.last_good = (last.front, last.back);
        let Some((k, _)) = self.gain else { return };
        self.integral = [0.0; 2];
        let dx = self.deviation(obs, reference);
        let target = SVector::<f64, M>::from([
            last.front + last.back - self.cfg.model.hover_thrust(),
            last.front - last.back,
        ]);
        let kz = k.fixed_view::<M, M>(0, 6).into_owned();
        if let Some(inv) = kz.try_inverse() {
            let z = inv * (-target - k * dx);
            let lim = self.cfg.integral_limit;
            if z.iter().all(|v| v.is_finite()) {
                self.integral = [z[0].clamp(-lim, lim), z[1].clamp(-lim, lim)];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::pid::test_loop;

    #[test]
    fn riccati_solution_satisfies_the_equation() {
        let cfg = LqrConfig::default();
        for dt in [0.01, 0.002, 0.05] {
            let (a, b) = discrete_model(&cfg.model, dt);
            let q = Mat::from_diagonal(&SVector::from(cfg.q));
            let r = SMatrix::<f64, M, M>::from_diagonal(&SVector::from(cfg.r));
            let p = solve_dare(&a, &b, &q, &r).unwrap();
            let btpb = (r + b.transpose() * p * b).try_inverse().unwrap();
            let rhs =
                a.transpose() * p * a - a.transpose() * p * b * btpb * b.transpose() * p * a + q;
            let residual = (p - rhs).norm() / p.norm();
            assert!(residual < 1e-9, "dt {dt}: relative residual {residual:e}");
            // Stabilising: every closed-loop eigenvalue inside the unit circle.
            let k = cfg.gain(dt).unwrap();
            let closed = a - b * k;
            let rho = closed
                .complex_eigenvalues()
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max);
            assert!(rho < 1.0, "dt {dt}: spectral radius {rho}");
            assert!(p.symmetric_eigenvalues().iter().all(|&l| l > 0.0));
        }
    }

    #[test]
    fn linearisation_matches_the_model_at_hover() {
        // Finite differences of eqs (1a)-(1c) at hover against the linear model's A and B.
        use heli_sim::model::{Inputs, derivative};
        let p = HeliParams::default();
        let (a, b) = hover_linearisation(&p);
        let h = p.hover_thrust();
        let f = |x: [f64; 6], du1: f64, u2: f64| {
            let u1 = h + du1;
            derivative(
                &p,
                &x,
                &Inputs {
                    front: (u1 + u2) / 2.0,
                    back: (u1 - u2) / 2.0,
                    ..Default::default()
                },
            )
        };
        let d = 1e-6;
        for j in 0..6 {
            let mut xp = [0.0; 6];
            xp[j] = d;
            let fp = f(xp, 0.0, 0.0);
            for i in 0..6 {
                assert!((fp[i] / d - a[(i, j)]).abs() < 1e-4, "A[{i},{j}]");
            }
        }
        for (j, (du1, u2)) in [(d, 0.0), (0.0, d)].into_iter().enumerate() {
            let fp = f([0.0; 6], du1, u2);
            for i in 0..6 {
                assert!((fp[i] / d - b[(i, j)]).abs() < 1e-4, "B[{i},{j}]");
            }
        }
    }

    #[test]
    fn law_matches_hand_computation_and_saturates() {
        let cfg = LqrConfig::default();
        let mut ctrl = Lqr::new(cfg.clone(), AutopilotConfig::default());
        let k = *ctrl.gain().unwrap();
        let obs = Observation::new(0.0, [0.01, 0.02, -0.03], [0.1, 0.0, 0.05]);
        let out = ctrl.update(&obs, &Reference::default(), 0.01);
        let x = SVector::<f64, N>::from([0.01, 0.02, -0.03, 0.1, 0.0, 0.05, 0.0, 0.0]);
        let u = -(k * x);
        let u1 = cfg.model.hover_thrust() + u[0];
        assert!((out.front + out.back - u1).abs() < 1e-12 && (out.u2 - u[1]).abs() < 1e-12);
        assert!((out.v1 - 0.02_f64.cos() * u1).abs() < 1e-12);
        assert!((out.v2 - 0.01_f64.cos() * 0.02_f64.sin() * u1).abs() < 1e-12);
        // A far-off elevation saturates u1 at the signal limit and freezes ∫e_ε.
        let mut ctrl = Lqr::new(cfg.clone(), AutopilotConfig::default());
        let low = Observation::new(obs.t, [-1.0, 0.0, 0.0], obs.rates);
        for _ in 0..1000 {
            let out = ctrl.update(&low, &Reference::default(), 0.01);
            assert!((out.front + out.back - 20.0).abs() < 1e-12);
        }
        assert_eq!(ctrl.integral, [0.0, 0.0]);
    }

    #[test]
    fn rotor_limits_also_freeze_the_integral() {
        // The rig's 2.85 N per rotor caps u1 at 5.7 N: far below the reference, u1 sits at
        // that cap and ∫e_ε must not wind up (without anti-windup it would reach the limit).
        let ap = AutopilotConfig {
            rotor_min: 0.0,
            rotor_max: 2.85,
            ..Default::default()
        };
        let mut ctrl = Lqr::new(LqrConfig::default(), ap);
        let low = Observation::new(0.0, [-0.5, 0.0, 0.0], [0.0; 3]);
        for _ in 0..5000 {
            let out = ctrl.update(&low, &Reference::default(), 0.01);
            assert!((out.front + out.back - 5.7).abs() < 1e-12);
        }
        assert_eq!(ctrl.integral, [0.0, 0.0]);
    }

    #[test]
    fn handover_gives_requested_output() {
        let mut ctrl = Lqr::new(LqrConfig::default(), AutopilotConfig::default());
        let obs = Observation::new(1.0, [0.1, 0.05, 0.4], [0.02, -0.1, 0.1]);
        let r = Reference {
            elevation: RefPoint {
                pos: 0.12,
                vel: 0.0,
                acc: 0.0,
            },
            travel: RefPoint {
                pos: 0.5,
                vel: 0.1,
                acc: 0.0,
            },
        };
        let last = Output {
            front: 2.3,
            back: 2.1,
            ..Default::default()
        };
        ctrl.handover(&last, &obs, &r);
        let out = ctrl.update(&obs, &r, 0.01);
        assert!(
            (out.front - 2.3).abs() < 1e-9 && (out.back - 2.1).abs() < 1e-9,
            "{out:?}"
        );
    }

    #[test]
    fn non_finite_observation_gives_the_safe_output() {
        let mut ctrl = Lqr::new(LqrConfig::default(), AutopilotConfig::default());
        let ok = Observation::default();
        let good = ctrl.update(&ok, &Reference::default(), 0.01);
        let bad = Observation::new(ok.t, [f64::NAN, 0.0, 0.0], ok.rates);
        let out = ctrl.update(&bad, &Reference::default(), 0.01);
        assert_eq!(out.fault, Some(Fault::NonFinite));
        assert_eq!((out.front, out.back), (good.front, good.back));
        assert!(ctrl.integral.iter().all(|z| z.is_finite()));
    }

    #[test]
    fn invalid_configuration_is_reported_not_panicked() {
        let cfg = LqrConfig {
            q: [0.0; N],
            ..Default::default()
        };
        assert!(cfg.validate().unwrap_err().contains("q.0"));
        let mut ctrl = cfg.build(AutopilotConfig::default());
        let out = ctrl.update(&Observation::default(), &Reference::default(), 0.01);
        assert_eq!(out.fault, Some(Fault::NonFinite));
        assert!(LqrConfig::default().validate().is_ok());
    }

    /// The design kept per thread is the one solved, bit for bit, and follows whatever it
    /// depends on (Q, R, the model, the period).
    #[test]
    fn the_kept_design_is_the_solved_one_and_follows_the_configuration() {
        let bits = |k: &Gain| k.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let a = LqrConfig::default();
        let mut q = a.clone();
        q.q[0] *= 2.0;
        let mut r = a.clone();
        r.r[1] *= 2.0;
        let mut model = a.clone();
        model.model.j_travel *= 1.1;
        for (cfg, dt) in [
            (&a, 0.01),
            (&q, 0.01),
            (&r, 0.01),
            (&model, 0.01),
            (&a, 0.005),
        ] {
            let solved = cfg.solve_gain(dt).unwrap();
            assert_eq!(bits(&cfg.gain(dt).unwrap()), bits(&solved));
            assert_eq!(bits(&cfg.gain(dt).unwrap()), bits(&solved), "kept");
        }
        let k = |cfg: &LqrConfig, dt| bits(&cfg.gain(dt).unwrap());
        assert_ne!(k(&a, 0.01), k(&q, 0.01));
        assert_ne!(k(&a, 0.01), k(&r, 0.01));
        assert_ne!(k(&a, 0.01), k(&model, 0.01));
        assert_ne!(k(&a, 0.01), k(&a, 0.005));
    }

    #[test]
    fn other_period_redesigns_the_gain() {
        let cfg = LqrConfig::default();
        let mut ctrl = Lqr::new(cfg.clone(), AutopilotConfig::default());
        ctrl.update(&Observation::default(), &Reference::default(), 0.005);
        let k = *ctrl.gain().unwrap();
        assert!((k - cfg.gain(0.005).unwrap()).norm() < 1e-12);
    }

    #[test]
    fn closed_loop_nominal_steps() {
        let mut ctrl = LqrConfig::default().build(AutopilotConfig::default());
        let run = test_loop::nominal_bounded("lqr", ctrl.as_mut());
        test_loop::assert_ends_within(&run, [0.01, 0.01]);
    }
}
