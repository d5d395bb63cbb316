//! The rigid-body model of eqs (1a)–(1c) and its fixed-step RK4 integrator.

use std::ops::{Add, Mul, Sub};

use crate::HeliParams;

/// Index of each state in [`State`]'s array form.
pub const ELEVATION: usize = 0;
/// Pitch θ.
pub const PITCH: usize = 1;
/// Travel ψ.
pub const TRAVEL: usize = 2;

/// The true mechanical state: angles (rad) and rates (rad/s), in the order
/// ε, θ, ψ, ε̇, θ̇, ψ̇.
pub type State = [f64; 6];

/// Forces and disturbances held constant over one integration step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Inputs {
    /// Front rotor thrust F_f, N.
    pub front: f64,
    /// Back rotor thrust F_b, N.
    pub back: f64,
    /// Additive angular accelerations on ε, θ, ψ, rad/s² (disturbance torques / J).
    pub accel_disturbance: [f64; 3],
}

/// State derivative of eqs (1a)–(1c), with u1 = F_f + F_b, u2 = F_f − F_b:
///
/// J_ε ε̈ = G cos ε + L_a cos θ u1, J_ψ ψ̈ = L_a cos ε sin θ u1, J_θ θ̈ = L_h u2.
pub fn derivative(p: &HeliParams, x: &State, u: &Inputs) -> State {
    let (eps, theta) = (x[ELEVATION], x[PITCH]);
    let u1 = u.front + u.back;
    let u2 = u.front - u.back;
    let d = &u.accel_disturbance;
    let eps_acc = (p.gravity_torque() * eps.cos() + p.l_a * theta.cos() * u1) / p.j_elevation;
    let theta_acc = p.l_h * u2 / p.j_pitch;
    let psi_acc = p.l_a * eps.cos() * theta.sin() * u1 / p.j_travel;
    [
        x[3],
        x[4],
        x[5],
        eps_acc + d[ELEVATION],
        theta_acc + d[PITCH],
        psi_acc + d[TRAVEL],
    ]
}

/// Largest angle increment, rad, for which a stage's sine and cosine come from the step's
/// start values by the angle-sum formulas (see [`Model::rk4_step`]). At 1/32 rad the first
/// dropped Taylor terms, δ⁸/8! and δ⁹/9!, are below 3·10⁻¹⁷: under one rounding of a value
/// of order 1. A stage moves an angle by h/2 · rate, so at 1 kHz physics this covers rates up
/// to 31 rad/s, far beyond flight; faster stages fall back to libm.
pub(crate) const SMALL_ANGLE: f64 = 1.0 / 32.0;

/// Below this increment, rad, the series stop at δ⁵ and δ⁴: the first dropped terms, δ⁶/6!
/// and δ⁷/7!, are below 5·10⁻¹⁸ at 1/256 rad (a twentieth of a rounding of 1). At 1 kHz
/// physics that covers stage rates up to 7.8 rad/s: nearly every stage of a flight.
pub(crate) const TINY_ANGLE: f64 = 1.0 / 256.0;

/// Below this increment, rad, the trigonometry an RK4 stage uses only itself (cos ε of
/// stages 2–4, sin θ and cos θ of stage 2: not carried to the next step) takes the angle-sum
/// formulas with sin δ and cos δ to δ³ and δ² only. Its error, under δ⁴/24 < 4·10⁻¹⁴, enters
/// the step's rates times h/3 · (G/J_ε or a_ε u1 or a_ψ u1) (≈ 10⁻³ at 1 kHz) and the angles
/// even less: under 10⁻¹⁶, a rounding of the state. At 1 kHz physics this covers rates up to
/// about 1 rad/s (2 rad/s for stages 2 and 3).
pub(crate) const STAGE_ANGLE: f64 = 1.0 / 1024.0;

/// The arithmetic of the formulas the scalar step and the packed one of [`crate::lanes`]
/// share: `f64`, and `wide::f64x4` (constants by `From<f64>`). One definition of each formula
/// keeps the two steps' operations, and so their bits, the same.
pub(crate) trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + From<f64>
{
}

impl<T: Copy + Add<Output = T> + Sub<Output = T> + Mul<Output = T> + From<f64>> Real for T {}

/// sin δ and cos δ to δ³ and δ² ([`STAGE_ANGLE`]'s series).
#[inline(always)]
pub(crate) fn stage_series<T: Real>(d: T) -> (T, T) {
    let d2 = d * d;
    (
        d - d * d2 * T::from(1.0 / 6.0),
        T::from(1.0) - T::from(0.5) * d2,
    )
}

/// sin δ and cos δ to δ⁵ and δ⁴ ([`TINY_ANGLE`]'s series, Horner form).
#[inline(always)]
pub(crate) fn tiny_series<T: Real>(d: T) -> (T, T) {
    use series::{C2, C4, S3, S5};
    let d2 = d * d;
    (
        d + d * d2 * (T::from(S3) + d2 * T::from(S5)),
        T::from(1.0) + d2 * (T::from(C2) + d2 * T::from(C4)),
    )
}

/// cos(a + δ) to δ³ from sin a, cos a, −cos a / 2 and −sin a / 6 (see [`ShiftFrom`]), the
/// start's cosine added last.
#[inline(always)]
pub(crate) fn stage_cos_series<T: Real>(sin: T, cos: T, cos_half: T, sin_sixth: T, d: T) -> T {
    (cos - sin * d) + d * d * (cos_half - sin_sixth * d)
}

/// ε̈ and ψ̈ (eqs 1a, 1b) given the trigonometry of ε and θ, the step's thrust terms
/// (a_ε u1, a_ψ u1) and a_g. cos ε is added last in ε̈: in the integrator it is the late
/// operand (the end of the step's dependency chain), a_ε u1 cos θ + d_ε is ready before it.
#[inline(always)]
pub(crate) fn accelerations<T: Real>(
    gravity: T,
    (lift, drive): (T, T),
    d: &[T; 3],
    cos_eps: T,
    (sin_theta, cos_theta): (T, T),
) -> (T, T) {
    (
        (lift * cos_theta + d[ELEVATION]) + gravity * cos_eps,
        drive * cos_eps * sin_theta + d[TRAVEL],
    )
}

/// sin and cos of a + δ for an RK4 stage, given those of a: the short series of
/// [`STAGE_ANGLE`] when |δ| is below it, else as [`small_shift`], else libm on `a + δ`.
#[inline(always)]
fn stage_sin_cos(sc: (f64, f64), a: f64, d: f64) -> (f64, f64) {
    if d.abs() <= STAGE_ANGLE {
        rotate(sc, stage_series(d))
    } else {
        small_shift(sc, d).map_or_else(|| (a + d).sin_cos(), |s| s.0)
    }
}

/// The Taylor coefficients of sin δ (S) and cos δ (C) the series use.
pub(crate) mod series {
    pub const S3: f64 = -1.0 / 6.0;
    pub const S5: f64 = 1.0 / 120.0;
    pub const S7: f64 = -1.0 / 5040.0;
    pub const C2: f64 = -0.5;
    pub const C4: f64 = 1.0 / 24.0;
    pub const C6: f64 = -1.0 / 720.0;
}

/// sin and cos of a small angle δ (|δ| ≤ [`SMALL_ANGLE`]) by their Taylor series to δ⁷ and δ⁶
/// (Horner form, multiplications only); to δ⁵ and δ⁴ when |δ| ≤ [`TINY_ANGLE`]; `None` for
/// a larger (or NaN) δ.
#[inline(always)]
fn small_sin_cos(d: f64) -> Option<(f64, f64)> {
    use series::{C2, C4, C6, S3, S5, S7};
    // The common case first: one comparison on the way to the short series.
    let a = d.abs();
    if a <= TINY_ANGLE {
        Some(tiny_series(d))
    } else if a <= SMALL_ANGLE {
        let d2 = d * d;
        Some((
            d + d * d2 * (S3 + d2 * (S5 + d2 * S7)),
            1.0 + d2 * (C2 + d2 * (C4 + d2 * C6)),
        ))
    } else {
        None
    }
}

/// sin and cos of a + δ, given sin a and cos a: the angle-sum formulas when |δ| ≤
/// [`SMALL_ANGLE`] (no libm call), else `None` (the caller then uses libm). Also returns
/// (sin δ, cos δ).
#[inline(always)]
fn small_shift((sin_a, cos_a): (f64, f64), d: f64) -> Option<((f64, f64), (f64, f64))> {
    small_sin_cos(d).map(|(sd, cd)| (rotate((sin_a, cos_a), (sd, cd)), (sd, cd)))
}

/// sin and cos of a + δ from those of a and of δ (the angle-sum formulas).
#[inline(always)]
pub(crate) fn rotate<T: Real>((sin_a, cos_a): (T, T), (sd, cd): (T, T)) -> (T, T) {
    (sin_a * cd + cos_a * sd, cos_a * cd - sin_a * sd)
}

/// The model with its constant coefficients folded once, so the integrator's stages do no
/// divisions: ε̈ = a_g cos ε + a_ε cos θ u1, θ̈ = a_θ u2, ψ̈ = a_ψ cos ε sin θ u1 (eqs 1a–1c
/// divided by the inertias; a_g = G/J_ε, a_ε = L_a/J_ε, a_θ = L_h/J_θ, a_ψ = L_a/J_ψ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    gravity: f64,
    elevation: f64,
    pitch: f64,
    travel: f64,
}

impl Model {
    /// a_g, a_ε, a_θ, a_ψ (for the packed step of [`crate::lanes`]).
    pub(crate) fn coefficients(&self) -> [f64; 4] {
        [self.gravity, self.elevation, self.pitch, self.travel]
    }

    /// Fold the coefficients of `p`.
    pub fn new(p: &HeliParams) -> Self {
        Self {
            gravity: p.gravity_torque() / p.j_elevation,
            elevation: p.l_a / p.j_elevation,
            pitch: p.l_h / p.j_pitch,
            travel: p.l_a / p.j_travel,
        }
    }

    /// Eqs (1a)–(1c) at `x`, given cos ε and (sin θ, cos θ) of `x` (the tests' view of the folded model).
    #[cfg(test)]
    fn derivative_with(
        &self,
        x: &State,
        u: &Inputs,
        cos_eps: f64,
        sin_cos_theta: (f64, f64),
    ) -> State {
        let u1 = u.front + u.back;
        let thrust = (self.elevation * u1, self.travel * u1);
        let (ae, ap) = self.accelerations(thrust, &u.accel_disturbance, cos_eps, sin_cos_theta);
        [
            x[3],
            x[4],
            x[5],
            ae,
            self.pitch * (u.front - u.back) + u.accel_disturbance[PITCH],
            ap,
        ]
    }

    /// [`accelerations`] of this model.
    #[inline(always)]
    fn accelerations(
        &self,
        thrust: (f64, f64),
        d: &[f64; 3],
        cos_eps: f64,
        sin_cos_theta: (f64, f64),
    ) -> (f64, f64) {
        accelerations(self.gravity, thrust, d, cos_eps, sin_cos_theta)
    }

    /// One classical fourth-order Runge–Kutta step of length `h` seconds of eqs (1a)–(1c).
    pub fn rk4_step(&self, x: &State, u: &Inputs, h: f64) -> State {
        self.rk4_step_trig(x, &Trig::of(x), u, h).0
    }

    /// [`Model::rk4_step`] given the trigonometry of `x`; also returns that of the new state,
    /// so a caller taking several steps in a row calls libm only for the first.
    ///
    /// Written out stage by stage for speed, with the arithmetic of the textbook step up to
    /// rounding: each stage's angles are the start's plus s·(previous stage's rates), its
    /// rates the start's plus s·(previous stage's accelerations). θ̈ = a_θ is constant over
    /// the step (u2 is held), so θ is a parabola: stages 2 and 3 have rate θ̇ + h/2 a_θ, the
    /// stage-4 pitch is θ + 2δ₃ (δ₃ = h/2 (θ̇ + h/2 a_θ), stage 3's increment, so its sine and
    /// cosine are stage 3's rotated by δ₃ again), and the step ends exactly there:
    /// θ₊ = θ + 2δ₃, θ̇₊ = θ̇ + h a_θ. Each stage's and the end's sine and cosine come from the
    /// start's by the angle-sum formulas with a Taylor series for the small increment
    /// (`small_shift`), accurate to rounding: no libm call at all for increments below
    /// [`SMALL_ANGLE`]; what a stage uses only itself (not carried) by a shorter series
    /// below [`STAGE_ANGLE`] (`stage_sin_cos`; a stage's cos ε by `ShiftFrom::stage_cos`).
    /// The elevation chain is written for a short dependency chain (see the body): each
    /// stage's ε increment as h/2 ε̇ + h²/4 a₁ (h ε̇ + h²/2 a₂) rather than h/2 · (ε̇ + h/2 a₁),
    /// cos ε added last in ε̈, a₃ last in ε's increment, and the carried trigonometry moved by
    /// that increment itself. Results differ from the textbook step with libm on every stage
    /// in the last bits only (property-tested).
    #[inline(always)]
    pub fn rk4_step_trig(&self, x: &State, trig: &Trig, u: &Inputs, h: f64) -> (State, Trig) {
        let (eps, theta) = (x[ELEVATION], x[PITCH]);
        let (x_de, x_dt, x_dp) = (x[3], x[4], x[5]);
        let u1 = u.front + u.back;
        let d = &u.accel_disturbance;
        let a_theta = self.pitch * (u.front - u.back) + d[PITCH];
        let (se, st) = (trig.elevation, trig.pitch);
        let thrust = (self.elevation * u1, self.travel * u1);
        let h2 = h / 2.0;
        // The pitch of each stage: θ + h/2 θ̇, then twice θ + δ₃ with δ₃ = h/2 (θ̇ + h/2 a_θ)
        // (stage 4's and the step's end: stage 3's rotated by δ₃ once more).
        let theta_rate = x_dt + h2 * a_theta;
        let st2 = stage_sin_cos(st, theta, h2 * x_dt);
        let d3 = h2 * theta_rate;
        let (st3, st4) = match small_shift(st, d3) {
            Some((st3, sc)) => (st3, rotate(st3, sc)),
            None => ((theta + d3).sin_cos(), (theta + 2.0 * d3).sin_cos()),
        };
        // The elevation chain (ε̈ needs cos ε of each stage's ε, which needs the previous
        // stage's ε̇, which needs its ε̈) bounds the step's time, not its instruction count:
        // each stage's ε increment is formed from the start's ε̇ plus the latest
        // acceleration times a constant (h/2 (ε̇ + h/2 a₁) = h/2 ε̇ + h²/4 a₁), so the
        // acceleration is one multiply-add away from the next cosine instead of three
        // operations, and the cosines take the Taylor terms times the start's sine and cosine
        // folded once per step (`ShiftFrom`).
        let from = ShiftFrom::new(se);
        // Stage 1 at x.
        let a1 = self.accelerations(thrust, d, se.1, st);
        let de2 = h2 * x_de;
        let a2 = self.accelerations(thrust, d, from.stage_cos(eps, de2), st2);
        let a3 = self.accelerations(thrust, d, from.stage_cos(eps, de2 + h2 * h2 * a1.0), st3);
        let a4 = self.accelerations(
            thrust,
            d,
            from.stage_cos(eps, h * x_de + h * h2 * a2.0),
            st4,
        );
        // The stages' rates: ε̇ and ψ̇ plus h/2 a₁, h/2 a₂, h a₃.
        let (r2, r3) = (
            (x_de + h2 * a1.0, x_dp + h2 * a1.1),
            (x_de + h2 * a2.0, x_dp + h2 * a2.1),
        );
        let r4p = x_dp + h * a3.1;
        let h6 = h / 6.0;
        // h/6 (ε̇ + 2 r₂ + 2 r₃ + r₄) with r₄ = ε̇ + h a₃: a₃ enters last.
        let de = h / 3.0 * (x_de + r2.0 + r3.0) + h * h6 * a3.0;
        let next = [
            eps + de,
            theta + 2.0 * d3,
            x[TRAVEL] + h6 * (x_dp + 2.0 * r2.1 + 2.0 * r3.1 + r4p),
            x_de + h6 * (a1.0 + 2.0 * a2.0 + 2.0 * a3.0 + a4.0),
            x_dt + h * a_theta,
            x_dp + h6 * (a1.1 + 2.0 * a2.1 + 2.0 * a3.1 + a4.1),
        ];
        let trig = Trig {
            elevation: from.carried(de, next[ELEVATION]),
            pitch: st4,
        };
        (next, trig)
    }
}

/// The sine and cosine of an RK4 step's start elevation a, with −cos a / 2 and −sin a / 6
/// (the δ² and δ³ coefficients of cos(a + δ) = cos a − sin a δ − cos a δ²/2 + sin a δ³/6 + …)
/// folded once per step: each stage's cos ε is then a short polynomial in its δ, the start's
/// cosine added last.
struct ShiftFrom {
    sin: f64,
    cos: f64,
    /// −cos a / 2.
    cos_half: f64,
    /// −sin a / 6.
    sin_sixth: f64,
}

impl ShiftFrom {
    #[inline(always)]
    fn new((sin, cos): (f64, f64)) -> Self {
        Self {
            sin,
            cos,
            cos_half: -0.5 * cos,
            sin_sixth: -1.0 / 6.0 * sin,
        }
    }

    /// cos(a + δ) for an RK4 stage (see [`STAGE_ANGLE`]): to δ³ below it, else as
    /// [`stage_sin_cos`].
    #[inline(always)]
    fn stage_cos(&self, a: f64, d: f64) -> f64 {
        if d.abs() <= STAGE_ANGLE {
            stage_cos_series(self.sin, self.cos, self.cos_half, self.sin_sixth, d)
        } else {
            stage_sin_cos((self.sin, self.cos), a, d).1
        }
    }

    /// sin and cos of a + δ carried to the next step, `to` = a + δ as rounded:
    /// [`small_shift`] by δ (the step's own increment, not `to` − a: one subtraction less on
    /// the chain), else libm on `to`.
    #[inline(always)]
    fn carried(&self, d: f64, to: f64) -> (f64, f64) {
        small_shift((self.sin, self.cos), d).map_or_else(|| to.sin_cos(), |s| s.0)
    }
}

/// (sin, cos) of ε and θ of a state: what [`Model::rk4_step_trig`] starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trig {
    /// (sin ε, cos ε).
    pub elevation: (f64, f64),
    /// (sin θ, cos θ).
    pub pitch: (f64, f64),
}

impl Trig {
    /// By libm.
    pub fn of(x: &State) -> Self {
        Self {
            elevation: x[ELEVATION].sin_cos(),
            pitch: x[PITCH].sin_cos(),
        }
    }
}

/// One RK4 step of `p`'s model ([`Model::rk4_step`]); a caller stepping one plant many times
/// should build the [`Model`] once.
pub fn rk4_step(p: &HeliParams, x: &State, u: &Inputs, h: f64) -> State {
    Model::new(p).rk4_step(x, u, h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// RK4 written out with [`derivative`] (libm trigonometry on every stage, divisions in
    /// every stage): the reference the fast step must agree with.
    fn reference_rk4(p: &HeliParams, x: &State, u: &Inputs, h: f64) -> State {
        let add =
            |a: &State, k: &State, s: f64| -> State { std::array::from_fn(|i| a[i] + s * k[i]) };
        let k1 = derivative(p, x, u);
        let k2 = derivative(p, &add(x, &k1, h / 2.0), u);
        let k3 = derivative(p, &add(x, &k2, h / 2.0), u);
        let k4 = derivative(p, &add(x, &k3, h), u);
        std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    #[test]
    fn folded_coefficients_match_the_equations() {
        let p = HeliParams::default();
        let m = Model::new(&p);
        let u = Inputs {
            front: 2.5,
            back: 1.7,
            accel_disturbance: [0.1, -0.2, 0.3],
        };
        for x in [
            [0.1, -0.3, 2.0, 0.5, -1.0, 0.2],
            [-0.4, 0.9, -7.0, 0.0, 0.0, 0.0],
        ] {
            let a = derivative(&p, &x, &u);
            let b = m.derivative_with(&x, &u, x[0].cos(), x[1].sin_cos());
            for i in 0..6 {
                assert!(
                    (a[i] - b[i]).abs() < 1e-12 * (1.0 + a[i].abs()),
                    "{i}: {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }

    #[test]
    fn small_angle_series_is_accurate_to_rounding_up_to_the_threshold() {
        for k in -1000..=1000 {
            let d = SMALL_ANGLE * f64::from(k) / 1000.0;
            let (s, c) = small_sin_cos(d).expect("within SMALL_ANGLE");
            assert!(
                (s - d.sin()).abs() <= 2.0 * f64::EPSILON * d.abs().max(f64::MIN_POSITIVE),
                "sin {d}"
            );
            assert!((c - d.cos()).abs() <= 2.0 * f64::EPSILON, "cos {d}");
        }
    }

    /// Ten steps in a row, each starting from the previous one's carried trigonometry (as
    /// the simulator runs one control period): still the textbook result to rounding.
    #[test]
    fn carried_trigonometry_stays_accurate_over_a_control_period() {
        let p = HeliParams::default();
        let m = Model::new(&p);
        let u = Inputs {
            front: 3.1,
            back: 2.2,
            accel_disturbance: [0.5, -0.3, 1.0],
        };
        for x0 in [
            [0.3, -0.2, 1.0, 2.0, -6.0, 1.5],
            [-0.5, 0.7, 0.0, -0.1, 25.0, 0.0],
        ] {
            let (mut a, mut b) = (x0, x0);
            let mut trig = Trig::of(&a);
            for _ in 0..10 {
                (a, trig) = m.rk4_step_trig(&a, &trig, &u, 1e-3);
                b = reference_rk4(&p, &b, &u, 1e-3);
                let exact = Trig::of(&a);
                for (got, want) in [(trig.elevation, exact.elevation), (trig.pitch, exact.pitch)] {
                    assert!((got.0 - want.0).abs() < 1e-14 && (got.1 - want.1).abs() < 1e-14);
                }
            }
            for i in 0..6 {
                assert!(
                    (a[i] - b[i]).abs() <= 1e-12 * (1.0 + b[i].abs()),
                    "{i}: {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }

    proptest! {
        /// A stage's cos ε from the start's sine and cosine (the δ² and δ³ terms folded with
        /// them) equals libm's cos(a + δ) within 4·10⁻¹⁴ + 2 ulp below [`STAGE_ANGLE`] (the
        /// series' dropped δ⁴/24) and to rounding beyond it (the longer series, libm), and
        /// the carried sine and cosine to rounding (2 ulp) below [`SMALL_ANGLE`].
        #[test]
        fn shifted_trigonometry_equals_libm(
            a in -1.6f64..1.6,
            d in prop_oneof![-STAGE_ANGLE..STAGE_ANGLE, -TINY_ANGLE..TINY_ANGLE, -SMALL_ANGLE..SMALL_ANGLE, -0.2f64..0.2],
        ) {
            let from = ShiftFrom::new(a.sin_cos());
            let exact = (a + d).sin_cos();
            let tol = if d.abs() <= STAGE_ANGLE { 4e-14 } else { 0.0 } + 4.0 * f64::EPSILON;
            prop_assert!((from.stage_cos(a, d) - exact.1).abs() <= tol, "stage cos {} {}", a, d);
            let (s, c) = from.carried(d, a + d);
            prop_assert!((s - exact.0).abs() <= 4.0 * f64::EPSILON, "sin {} {}", a, d);
            prop_assert!((c - exact.1).abs() <= 4.0 * f64::EPSILON, "cos {} {}", a, d);
        }

        /// The longest chain the simulator carries the trigonometry over at its default rates
        /// (re-anchored at the start of the first step after [`crate::simulator::REANCHOR_SUBSTEPS`]
        /// carried sub-steps, so up to 63 + 10 = 73 steps of 1 ms at 100 Hz control, each from
        /// the previous one's carried sine and cosine): every step's state within 10⁻¹² of textbook RK4 with libm
        /// on every stage, chained, and the carried sine and cosine within 10⁻¹⁴ of libm's on
        /// the state reached, over every series branch (slow and fast rates, both sides of
        /// [`TINY_ANGLE`]).
        #[test]
        fn carried_period_equals_the_textbook_steps(
            eps in -1.2f64..1.2, theta in -1.6f64..1.6,
            rates in proptest::array::uniform3(-40.0f64..40.0),
            scale in prop_oneof![Just(1e-3), Just(0.1), Just(1.0)],
            front in -5.0f64..20.0, back in -5.0f64..20.0, dist in proptest::array::uniform3(-2.0f64..2.0),
        ) {
            let p = HeliParams::default();
            let m = Model::new(&p);
            let u = Inputs { front, back, accel_disturbance: dist };
            let x0 = [eps, theta, 0.5, rates[0] * scale, rates[1] * scale, rates[2] * scale];
            let (mut a, mut b) = (x0, x0);
            let mut trig = Trig::of(&a);
            for _ in 0..crate::simulator::REANCHOR_SUBSTEPS - 1 + 10 {
                (a, trig) = m.rk4_step_trig(&a, &trig, &u, 1e-3);
                b = reference_rk4(&p, &b, &u, 1e-3);
                for i in 0..6 {
                    prop_assert!((a[i] - b[i]).abs() <= 1e-12 * (1.0 + b[i].abs()), "{}: {} vs {}", i, a[i], b[i]);
                }
                let exact = Trig::of(&a);
                for (got, want) in [(trig.elevation, exact.elevation), (trig.pitch, exact.pitch)] {
                    prop_assert!((got.0 - want.0).abs() < 1e-14 && (got.1 - want.1).abs() < 1e-14);
                }
            }
        }

        /// The fast step (folded coefficients, angle-sum trigonometry, libm fall-back for
        /// fast stages) equals textbook RK4 on eqs (1a)–(1c) to rounding, slow or fast.
        #[test]
        fn fast_rk4_equals_the_textbook_step(
            eps in -1.2f64..1.2, theta in -1.6f64..1.6, psi in -10.0f64..10.0,
            rates in proptest::array::uniform3(-80.0f64..80.0),
            front in -5.0f64..20.0, back in -5.0f64..20.0, dist in proptest::array::uniform3(-2.0f64..2.0),
            h in prop_oneof![Just(1e-3), Just(2.5e-3), 1e-4f64..1e-2],
        ) {
            let p = HeliParams::default();
            let x = [eps, theta, psi, rates[0], rates[1], rates[2]];
            let u = Inputs { front, back, accel_disturbance: dist };
            let a = Model::new(&p).rk4_step(&x, &u, h);
            let b = reference_rk4(&p, &x, &u, h);
            for i in 0..6 {
                prop_assert!((a[i] - b[i]).abs() <= 1e-12 * (1.0 + b[i].abs()), "{}: {} vs {}", i, a[i], b[i]);
            }
        }
    }
}
