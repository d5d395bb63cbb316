//! The reference generator: set-point steps shaped into x*, ẋ*, ẍ*, either by the paper's
//! critically damped second-order filter (Figure 3, ω_n = 5 rad/s: the reproduction) or, in
//! flight, by a shaper that also limits the acceleration and the jerk to what the helicopter
//! can follow ([`LimitedShaper`], limits from [`FlightLimits::derive`]).
//!
//! The second-order filter, faster, also smooths the autopilot's pitch command θ* (eq. 6).

use super::RefPoint;
use super::hover::HoverConfig;
use super::spec::{Axes, Axis, GainSpec, Rule, Spec, Visit, VisitMut, WHOLE};
use crate::gain;
use serde::{Deserialize, Serialize};

/// eˣ remembered for the last x asked for: a control loop asks for the same decay
/// (e^(−ω dt) of a fixed ω and period) every tick, and libm's `exp` costs about 100
/// instructions. Bit-identical to calling `exp` (a pure function of x's bits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LastExp {
    arg: u64,
    value: f64,
}

impl Default for LastExp {
    fn default() -> Self {
        // exp(NaN) is NaN, so the starting pair is consistent too.
        Self {
            arg: f64::NAN.to_bits(),
            value: f64::NAN,
        }
    }
}

impl LastExp {
    /// eˣ.
    #[inline]
    pub(crate) fn exp(&mut self, x: f64) -> f64 {
        if x.to_bits() != self.arg {
            self.arg = x.to_bits();
            self.value = x.exp();
        }
        self.value
    }
}

/// Critically damped second-order filter ẍ = ω² (r − x) − 2ω ẋ, discretised exactly for an
/// input held constant over each step (unconditionally stable at any ω·dt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrderFilter {
    omega: f64,
    pos: f64,
    vel: f64,
    target: f64,
    decay: LastExp,
}

impl SecondOrderFilter {
    /// A filter of natural frequency `omega` (rad/s) at rest at `initial`.
    pub fn new(omega: f64, initial: f64) -> Self {
        Self {
            omega,
            pos: initial,
            vel: 0.0,
            target: initial,
            decay: LastExp::default(),
        }
    }

    /// The set-point the output is moving to.
    pub fn target(&self) -> f64 {
        self.target
    }

    /// Move the set-point; the output follows smoothly from where it is.
    pub fn set_target(&mut self, target: f64) {
        self.target = target;
    }

    /// Jump the filter to rest at `value` (used when a new flight starts).
    pub fn reset(&mut self, value: f64) {
        *self = Self::new(self.omega, value);
    }

    /// The present output without advancing time.
    pub fn output(&self) -> RefPoint {
        let w = self.omega;
        RefPoint {
            pos: self.pos,
            vel: self.vel,
            acc: w * w * (self.target - self.pos) - 2.0 * w * self.vel,
        }
    }

    /// Advance by `dt` seconds and return the new output.
    ///
    /// With y = x − r the exact solution is y(t) = (A + B t) e^{−ωt}, A = y₀, B = ẏ₀ + ω y₀.
    pub fn step(&mut self, dt: f64) -> RefPoint {
        let w = self.omega;
        let a = self.pos - self.target;
        let b = self.vel + w * a;
        let decay = self.decay.exp(-w * dt);
        self.pos = self.target + (a + b * dt) * decay;
        self.vel = (b - w * (a + b * dt)) * decay;
        self.output()
    }
}

/// The `sqrt_controller` of nested trajectory shapers: a rate command that reaches `error`
/// = 0 with at most `limit` of the next derivative: linear (gain `k`) near zero, √(2 limit
/// |error|) beyond, continuous where they meet.
fn sqrt_controller(error: f64, k: f64, limit: f64) -> f64 {
    let linear = limit / (k * k);
    if error.abs() <= linear || !limit.is_finite() {
        k * error
    } else {
        error.signum() * (2.0 * limit * (error.abs() - linear / 2.0)).sqrt()
    }
}

/// A set-point shaper whose output stays within an acceleration and a jerk limit, without
/// overshoot, in two stages:
/// 1. an acceleration-limited path x₁: position error → velocity command (a `sqrt_controller`
///    braking at 70 % of the limit), velocity error → acceleration (gain 2ω, clamped to the
///    limit), integrated exactly over the tick;
/// 2. x* = x₁ through a critically damped second-order filter of ω₂ = j_max / (0.6 a_max),
///    discretised exactly for x₁ linear over the tick. Its impulse response is non-negative,
///    so |ẍ*| ≤ a_max and x* never passes a set-point x₁ does not pass; and x₁'s acceleration
///    swings by at most 2 a_max, which the filter spreads at most at 2 a_max ω₂ / e ≈ 0.74 a_max
///    ω₂ < j_max.
///
/// For small steps stage 1 is the paper's linear law (ẍ = ω² (r − x) − 2ω ẋ: gains ω/2, 2ω).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitedShaper {
    omega: f64,
    acc_max: f64,
    /// Largest braking a lowered limit may use (see [`Self::step`]).
    brake_max: f64,
    omega_jerk: f64,
    /// Stage 1: position and velocity of the acceleration-limited path.
    path: (f64, f64),
    /// Stage 2: position and velocity of the output.
    pos: f64,
    vel: f64,
    acc: f64,
    target: f64,
    /// e^(−ω₂ dt) of the last step.
    decay: LastExp,
}

/// Share of the acceleration limit stage 1 brakes with (the rest absorbs its velocity loop's
/// lag, so that it does not overshoot).
const BRAKING: f64 = 0.7;
/// ω₂ = j_max / (JERK_SHARE a_max) (see [`LimitedShaper`]; 0.74 would use the whole bound).
const JERK_SHARE: f64 = 0.6;

impl LimitedShaper {
    /// At rest at `initial`, natural frequency `omega`, limits `acc_max` (rad/s²) and
    /// `jerk_max` (rad/s³), both > 0.
    pub fn new(omega: f64, acc_max: f64, jerk_max: f64, initial: f64) -> Self {
        Self {
            omega,
            acc_max,
            brake_max: acc_max,
            omega_jerk: jerk_max / (JERK_SHARE * acc_max),
            path: (initial, 0.0),
            pos: initial,
            vel: 0.0,
            acc: 0.0,
            target: initial,
            decay: LastExp::default(),
        }
    }

    /// The present output.
    pub fn output(&self) -> RefPoint {
        RefPoint {
            pos: self.pos,
            vel: self.vel,
            acc: self.acc,
        }
    }

    /// New limits from the next step on, keeping the state (both stages' positions, rates
    /// and the output's acceleration): for limits that change gradually in flight.
    pub fn set_limits(&mut self, acc_max: f64, jerk_max: f64) {
        // The braking after a lowered limit may use up to the largest limit since the path
        // last needed no such braking (the limit the path was planned with).
        self.brake_max = self.brake_max.max(acc_max);
        self.acc_max = acc_max;
        self.omega_jerk = jerk_max / (JERK_SHARE * acc_max);
    }

    /// Advance by `dt` seconds.
    pub fn step(&mut self, dt: f64) -> RefPoint {
        let (w, a) = (self.omega, self.acc_max);
        let (x0, v0) = self.path;
        let error = self.target - x0;
        let vel_cmd = sqrt_controller(error, w / 2.0, BRAKING * a);
        let mut acc = (2.0 * w * (vel_cmd - v0)).clamp(-a, a);
        // After the limit was lowered in flight ([`Self::set_limits`]) the path may move faster
        // than the new limit can stop it at the set-point: it then brakes with what stopping
        // there needs, v²/(2|e|), capped at the earlier limit (`brake_max`), so the reference
        // does not overshoot. With fixed limits `brake_max` is the limit: a new target inside
        // the stopping distance is braked for at ±a and overshot, never more than |a|.
        let need = if v0 * error > 0.0 {
            v0 * v0 / (2.0 * error.abs())
        } else {
            0.0
        };
        if need > a {
            acc = -v0.signum() * need.min(self.brake_max);
        } else {
            self.brake_max = a;
        }
        let x1 = x0 + v0 * dt + acc * dt * dt / 2.0;
        self.path = (x1, v0 + acc * dt);
        // Stage 2, exact for the ramp input x0 + r t: y − (x(t) − 2r/ω₂) decays as
        // (A + B t) e^{−ω₂ t}.
        let w2 = self.omega_jerk;
        let r = (x1 - x0) / dt;
        let a0 = self.pos - (x0 - 2.0 * r / w2);
        let b0 = self.vel - r + w2 * a0;
        let decay = self.decay.exp(-w2 * dt);
        self.pos = x1 - 2.0 * r / w2 + (a0 + b0 * dt) * decay;
        self.vel = r + (b0 - w2 * (a0 + b0 * dt)) * decay;
        self.acc = w2 * w2 * (x1 - self.pos) - 2.0 * w2 * self.vel;
        self.output()
    }
}

/// Acceleration and jerk limits of the flight reference, per axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightLimits {
    /// Largest |ε̈*|, rad/s².
    pub elevation_acc: f64,
    /// Largest |ε⃛*|, rad/s³.
    pub elevation_jerk: f64,
    /// Largest |ψ̈*|, rad/s².
    pub travel_acc: f64,
    /// Largest |ψ⃛*|, rad/s³.
    pub travel_jerk: f64,
}

/// The share of each physical limit the flight reference may use (the rest is left to the
/// feedback: disturbances, model error, the controllers' own transients).
pub const FLIGHT_MARGIN: f64 = 0.7;

/// The largest pitch the flight reference plans for, as a share of the pitch-command limit:
/// the travel's tilt ([`FLIGHT_MARGIN`] of it) and a third of the margin left, which braking
/// the elevation at full rate may add while the travel accelerates at full tilt (at ε = 0; at
/// an elevation ε the same forces need tan θ / cos² ε). What is left is the feedback's.
pub const FLIGHT_PITCH_SHARE: f64 = 0.8;

impl FlightLimits {
    /// The limits a helicopter of `model` can follow with the autopilot limits `ap`
    /// (signal saturation, pitch-command limit, rotor limits), with [`FLIGHT_MARGIN`]:
    /// - travel: the tilt θ_t = margin · min(θ*_max, acos(v1_h / u1_max)) at hover
    ///   (v1_h = −G/L_a, u1_max = 90 % of both rotors' maximum, 10 % kept for the pitch),
    ///   ψ̈ = (L_a/J_ψ) v1_h tan θ_t (eq. 3b with v2 = v1 tan θ);
    /// - elevation: margin · (L_a/J_ε) · the smaller of the collective's headroom above hover
    ///   at that tilt (min(signal limit, u1_max cos θ_t) − v1_h) and below it (v1_h − 0.2 v1_h,
    ///   so v1 stays positive and the thrust need not reverse; with `reverse_thrust` off also
    ///   at most (v1_h − v1_min) / margin, so the braking the reference asks for keeps v1
    ///   above the floor the autopilot then holds it at; and at most v1_h (1 − tan θ_t /
    ///   tan θ_c) / margin, θ_c = θ_t · [`FLIGHT_PITCH_SHARE`] / margin: travelling at full
    ///   tilt while the elevation brakes at full rate, v1 drops to v1_h tan θ_t / tan θ_c, and
    ///   the tilt that keeps the horizontal force, atan(v1_h tan θ_t / v1), stays within θ_c,
    ///   a third of the margin the travel leaves to the limit; at ε = 0);
    /// - jerk: the travel acceleration is reached no faster than twice the time the pitch
    ///   needs to follow: to swing to θ_t and stop at the largest u2 left at hover
    ///   (bang-bang: 2 √(θ_t J_θ / (L_h u2_max))), after the θ* filter's lag behind a ramp
    ///   (2/ω, ω its `pitch_filter_omega`); the elevation's in 4 rotor lags + 0.1 s.
    pub fn derive(
        model: &heli_sim::HeliParams,
        ap: &super::autopilot::AutopilotConfig,
        rotor_lag: f64,
    ) -> Self {
        Self::derive_at(model, ap, rotor_lag, -model.gravity_torque() / model.l_a)
    }

    /// [`FlightLimits::derive`] for a hover thrust `hover` (N) in place of the model's −G/L_a
    /// (the in-flight estimate of [`super::hover`]); the model's arms and inertias are kept.
    pub fn derive_at(
        model: &heli_sim::HeliParams,
        ap: &super::autopilot::AutopilotConfig,
        rotor_lag: f64,
        hover: f64,
    ) -> Self {
        Self::derive_with(
            &Gains::of(model),
            ap,
            rotor_lag,
            hover,
            f64::acos,
            tilt_trig,
            |tilt, u2_max| follow(model, ap, tilt, u2_max),
        )
    }

    /// [`FlightLimits::derive_at`] with the rotors' tilt limit acos(v1_h / u1_max) from
    /// `rotor_tilt` (any value ≥ the pitch limit where the pitch limit is the smaller),
    /// (tan θ_t, cos θ_t, tan θ_t / tan θ_c) of the tilt θ_t from `trig` ([`tilt_trig`]) and
    /// the pitch's follow time from `follow_of` (tilt, u2_max; [`follow`]) ([`HoverLimits`]
    /// remembers them), the model's gains from `gains`.
    fn derive_with(
        gains: &Gains,
        ap: &super::autopilot::AutopilotConfig,
        rotor_lag: f64,
        hover: f64,
        rotor_tilt: impl FnOnce(f64) -> f64,
        trig: impl FnOnce(f64) -> (f64, f64, f64),
        follow_of: impl FnOnce(f64, f64) -> f64,
    ) -> Self {
        let v1_h = hover.max(ap.v1_min);
        let u1_max = 2.0 * ap.rotor_max * 0.9;
        let tilt_rotors = if u1_max.is_finite() && u1_max > v1_h {
            rotor_tilt(v1_h / u1_max)
        } else if u1_max.is_finite() {
            0.0
        } else {
            f64::INFINITY
        };
        let tilt = FLIGHT_MARGIN * ap.pitch_limit.min(tilt_rotors);
        let (tan_tilt, cos_tilt, tan_ratio) = trig(tilt);
        let travel_acc = gains.travel * (v1_h * tan_tilt).min(ap.signal_limit);
        let up = ap.signal_limit.min(u1_max * cos_tilt) - v1_h;
        // Braking (and so, the limit being symmetric, climbing) at most to v1 = 0.2 v1_h;
        // without thrust reversal also no lower than the v1 floor the autopilot holds.
        // And no lower than the collective that still gives the travel's force within θ_c.
        let combined = if tan_ratio.is_finite() {
            v1_h * (1.0 - tan_ratio) / FLIGHT_MARGIN
        } else {
            f64::INFINITY
        };
        let floor = if ap.reverse_thrust {
            f64::INFINITY
        } else {
            (v1_h - ap.v1_min) / FLIGHT_MARGIN
        };
        let down = (0.8 * v1_h).min(floor).min(combined);
        let elevation_acc = gains.elevation * up.min(down).max(0.0);
        let u2_max = ap
            .signal_limit
            .min(2.0 * (ap.rotor_max - v1_h / 2.0))
            .max(1e-3);
        let follow = follow_of(tilt, u2_max);
        Self {
            elevation_acc,
            elevation_jerk: elevation_acc / (4.0 * rotor_lag + 0.1),
            travel_acc,
            travel_jerk: travel_acc / (2.0 * follow),
        }
    }
}

/// The model's quotients [`FlightLimits::derive_with`] uses (the same operations on the same
/// operands whenever they are computed, so [`HoverLimits`] computes them once).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Gains {
    /// L_a / J_ψ.
    travel: f64,
    /// margin · L_a / J_ε.
    elevation: f64,
}

impl Gains {
    fn of(model: &heli_sim::HeliParams) -> Self {
        Self {
            travel: model.l_a / model.j_travel,
            elevation: FLIGHT_MARGIN * model.l_a / model.j_elevation,
        }
    }
}

/// (tan θ_t, cos θ_t, tan θ_t / tan θ_c) of the travel tilt θ_t, θ_c = θ_t ·
/// [`FLIGHT_PITCH_SHARE`] / [`FLIGHT_MARGIN`] the largest tilt planned for (see
/// [`FlightLimits::derive`]; NaN for θ_t = 0, where no travel needs a tilt).
fn tilt_trig(tilt: f64) -> (f64, f64, f64) {
    let combined = tilt * (FLIGHT_PITCH_SHARE / FLIGHT_MARGIN);
    let tan = tilt.tan();
    (tan, tilt.cos(), tan / combined.tan())
}

/// The time for the pitch to swing to `tilt` and stop at the differential `u2_max`
/// (bang-bang), twice: 2 √(tilt J_θ / (L_h u2_max)) (see [`FlightLimits::derive`]).
fn swing(model: &heli_sim::HeliParams, tilt: f64, u2_max: f64) -> f64 {
    2.0 * (tilt * model.j_pitch / (model.l_h * u2_max)).sqrt()
}

/// The time the pitch needs to follow a travel acceleration of tilt `tilt`: the θ* filter's
/// lag behind a ramp (2/ω, ω = `pitch_filter_omega`) and then [`swing`].
fn follow(
    model: &heli_sim::HeliParams,
    ap: &super::autopilot::AutopilotConfig,
    tilt: f64,
    u2_max: f64,
) -> f64 {
    swing(model, tilt, u2_max) + 2.0 / ap.pitch_filter_omega
}

/// [`FlightLimits::derive_at`] of one model, autopilot and rotor lag for a hover thrust that
/// moves every period (the pilot's in-flight scaling): the same limits bit for bit, without
/// the four libm calls per period while the pitch limit, not the rotors, bounds the tilt, and
/// with the model's quotients and the pitch's [`follow`] time (divisions and a square root)
/// kept.
/// acos(x) is skipped where it surely exceeds the pitch limit (x at least 10⁻⁹ below
/// cos(pitch limit): acos falls faster than 1 per unit there, far more than its rounding), and
/// the last tilt's [`tilt_trig`] is kept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverLimits {
    model: heli_sim::HeliParams,
    ap: super::autopilot::AutopilotConfig,
    rotor_lag: f64,
    /// acos(x) > the pitch limit for every x ≤ this (−∞: always call acos).
    acos_beyond: f64,
    /// The last tilt's bits with its [`tilt_trig`].
    tilt: (u64, (f64, f64, f64)),
    /// [`FlightLimits::derive_with`]'s model quotients.
    gains: Gains,
    /// The last (tilt, u2_max)'s bits with its [`follow`] time.
    follow: ((u64, u64), f64),
}

impl HoverLimits {
    /// For `model`, the autopilot limits `ap` and the rotor lag `rotor_lag` (s).
    pub fn new(
        model: &heli_sim::HeliParams,
        ap: &super::autopilot::AutopilotConfig,
        rotor_lag: f64,
    ) -> Self {
        let pl = ap.pitch_limit;
        let acos_beyond = if pl > 0.0 && pl < 3.0 {
            pl.cos() - 1e-9
        } else {
            f64::NEG_INFINITY
        };
        Self {
            model: *model,
            ap: *ap,
            rotor_lag,
            acos_beyond,
            tilt: (f64::NAN.to_bits(), (f64::NAN, f64::NAN, f64::NAN)),
            gains: Gains::of(model),
            follow: ((f64::NAN.to_bits(), f64::NAN.to_bits()), f64::NAN),
        }
    }

    /// [`FlightLimits::derive_at`] for the hover thrust `hover`, N.
    pub fn at(&mut self, hover: f64) -> FlightLimits {
        let beyond = self.acos_beyond;
        let (model, ap) = (&self.model, &self.ap);
        let last = &mut self.tilt;
        let last_follow = &mut self.follow;
        FlightLimits::derive_with(
            &self.gains,
            &self.ap,
            self.rotor_lag,
            hover,
            |x| if x <= beyond { f64::INFINITY } else { x.acos() },
            |t| {
                if t.to_bits() != last.0 {
                    *last = (t.to_bits(), tilt_trig(t));
                }
                last.1
            },
            |tilt, u2_max| {
                let key = (tilt.to_bits(), u2_max.to_bits());
                if key != last_follow.0 {
                    *last_follow = (key, follow(model, ap, tilt, u2_max));
                }
                last_follow.1
            },
        )
    }
}

impl Default for FlightLimits {
    /// The limits of Table 1's helicopter with the default (paper) autopilot limits.
    fn default() -> Self {
        Self::derive(
            &heli_sim::HeliParams::default(),
            &super::autopilot::AutopilotConfig::default(),
            0.0,
        )
    }
}

/// Settings of the reference generator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceConfig {
    /// Natural frequency ω_n of the critically damped reference filter, rad/s (Table 2: 5).
    pub omega_n: f64,
    /// Shape the set-points within these limits (the flight reference); `None` (absent from
    /// a gains file) is the paper's unlimited filter.
    pub limits: Option<FlightLimits>,
    /// The in-flight hover-thrust estimate that scales `limits` to the plant flown
    /// ([`super::hover`]); `tau` = 0 keeps the limits as configured.
    pub hover: HoverConfig,
}

impl Default for ReferenceConfig {
    /// The flight reference of Table 1's helicopter under the paper's limits.
    fn default() -> Self {
        Self {
            omega_n: 5.0,
            limits: Some(FlightLimits::default()),
            hover: Default::default(),
        }
    }
}

/// A row for the flight limit `$field` (a number only while the limits are on).
macro_rules! limit {
    ($field:ident, $unit:expr, $suffix:expr, $what:expr) => {
        GainSpec::new(
            concat!("limits.", stringify!($field)),
            $unit,
            Rule::Positive,
            concat!(
                "flight reference: largest ",
                $what,
                " (derived from the profile at start)"
            ),
            |r: &Self| r.limits.map(|l| l.$field),
            |r: &mut Self, v| {
                if let Some(l) = &mut r.limits {
                    l.$field = v;
                }
            },
        )
        .param($suffix, 0.001, 1000.0)
    };
}

/// The hover estimate's part of [`ReferenceConfig`]: `reference.hover.*`, `REF_HOVER_*`.
pub const HOVER: Axis = Axis::new("HOVER", "hover");

impl ReferenceConfig {
    /// The spec rows (control::spec), PARAM `REF_<suffix>`: ω_n and the flight limits (no
    /// number while the limits are off: the paper's reference); the hover estimate's rows are
    /// [`HoverConfig::SPEC`] (part [`HOVER`]). Not tuned (no row has a search range): the
    /// limits are derived from the profile (`eval::run::gains_for_profile`).
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        gain!(omega_n, "rad/s", Positive, "reference filter natural frequency omega_n (Fig. 3)").param("WN", 0.1, 50.0),
        limit!(elevation_acc, "rad/s^2", "ACC_E", "elevation acceleration"),
        limit!(elevation_jerk, "rad/s^3", "JERK_E", "elevation jerk"),
        limit!(travel_acc, "rad/s^2", "ACC_T", "travel acceleration"),
        limit!(travel_jerk, "rad/s^3", "JERK_T", "travel jerk"),
    ]);

    /// The paper's reference: the unlimited critically damped filter at `omega_n` (for the
    /// controllers' unit tests).
    #[cfg(test)]
    pub fn paper(omega_n: f64) -> Self {
        Self {
            omega_n,
            limits: None,
            hover: Default::default(),
        }
    }
}

impl Axes for ReferenceConfig {
    fn visit(&self, v: &mut impl Visit) {
        v.axis(WHOLE, self, &Self::SPEC);
        v.axis(HOVER, &self.hover, &HoverConfig::SPEC);
    }

    fn visit_mut(&mut self, v: &mut impl VisitMut) {
        v.axis(WHOLE, self, &Self::SPEC);
        v.axis(HOVER, &mut self.hover, &HoverConfig::SPEC);
    }
}

/// One axis's shaper: the paper's filter or the limited one.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Shaper {
    Paper(SecondOrderFilter),
    Limited(LimitedShaper),
}

impl Shaper {
    fn new(omega: f64, limits: Option<(f64, f64)>, initial: f64) -> Self {
        match limits {
            Some((acc, jerk)) => Self::Limited(LimitedShaper::new(omega, acc, jerk, initial)),
            None => Self::Paper(SecondOrderFilter::new(omega, initial)),
        }
    }

    fn set_target(&mut self, target: f64) {
        match self {
            Self::Paper(f) => f.set_target(target),
            Self::Limited(f) => f.target = target,
        }
    }

    fn target(&self) -> f64 {
        match self {
            Self::Paper(f) => f.target(),
            Self::Limited(f) => f.target,
        }
    }

    fn output(&self) -> RefPoint {
        match self {
            Self::Paper(f) => f.output(),
            Self::Limited(f) => f.output(),
        }
    }

    fn step(&mut self, dt: f64) -> RefPoint {
        match self {
            Self::Paper(f) => f.step(dt),
            Self::Limited(f) => f.step(dt),
        }
    }
}

/// One timed set-point change of a step sequence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointStep {
    /// Time the step is applied, s.
    pub t: f64,
    /// Elevation set-point ε, rad.
    pub elevation: f64,
    /// Travel set-point ψ, rad (unwrapped: several turns allowed).
    pub travel: f64,
}

/// ε* and ψ* generators fed by a sequence of timed set-point steps.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceGenerator {
    elevation: Shaper,
    travel: Shaper,
    steps: Vec<SetpointStep>,
    next: usize,
}

impl ReferenceGenerator {
    /// Start at rest at the given angles with a (possibly empty) schedule of steps,
    /// which is sorted by time.
    pub fn new(config: &ReferenceConfig, elevation: f64, travel: f64) -> Self {
        let l = config.limits;
        Self {
            elevation: Shaper::new(
                config.omega_n,
                l.map(|l| (l.elevation_acc, l.elevation_jerk)),
                elevation,
            ),
            travel: Shaper::new(
                config.omega_n,
                l.map(|l| (l.travel_acc, l.travel_jerk)),
                travel,
            ),
            steps: Vec::new(),
            next: 0,
        }
    }

    /// Replace the schedule of timed steps (applied as time passes in [`Self::step`]).
    pub fn with_schedule(mut self, mut steps: Vec<SetpointStep>) -> Self {
        steps.sort_by(|a, b| a.t.total_cmp(&b.t));
        self.steps = steps;
        self.next = 0;
        self
    }

    /// Set new targets now (a ground station's set-point).
    pub fn set_target(&mut self, elevation: f64, travel: f64) {
        self.elevation.set_target(elevation);
        self.travel.set_target(travel);
    }

    /// Targets in force: (ε, ψ).
    pub fn target(&self) -> (f64, f64) {
        (self.elevation.target(), self.travel.target())
    }

    /// New settings (ω_n, limits), continuing from the present position and rate of each
    /// axis towards the same targets.
    pub fn set_config(&mut self, config: &ReferenceConfig) {
        let l = config.limits;
        let axes = [
            (
                &mut self.elevation,
                l.map(|l| (l.elevation_acc, l.elevation_jerk)),
            ),
            (&mut self.travel, l.map(|l| (l.travel_acc, l.travel_jerk))),
        ];
        for (shaper, limits) in axes {
            let (now, target) = (shaper.output(), shaper.target());
            let mut next = Shaper::new(config.omega_n, limits, now.pos);
            match &mut next {
                Shaper::Paper(f) => f.vel = now.vel,
                Shaper::Limited(f) => (f.path.1, f.vel) = (now.vel, now.vel),
            }
            next.set_target(target);
            *shaper = next;
        }
    }

    /// New flight-reference limits, keeping every shaper's state (the in-flight adaptation of
    /// [`super::hover`]); no effect on an axis flying the paper's unlimited filter.
    pub fn set_limits(&mut self, l: &FlightLimits) {
        for (shaper, (acc, jerk)) in [
            (&mut self.elevation, (l.elevation_acc, l.elevation_jerk)),
            (&mut self.travel, (l.travel_acc, l.travel_jerk)),
        ] {
            if let Shaper::Limited(f) = shaper {
                f.set_limits(acc, jerk);
            }
        }
    }

    /// Present reference without advancing time.
    pub fn output(&self) -> super::Reference {
        super::Reference {
            elevation: self.elevation.output(),
            travel: self.travel.output(),
        }
    }

    /// Apply every scheduled step due by time `t` (s), then advance both filters by `dt`.
    pub fn step(&mut self, t: f64, dt: f64) -> super::Reference {
        while let Some(s) = self.steps.get(self.next).filter(|s| s.t <= t + 1e-9) {
            self.set_target(s.elevation, s.travel);
            self.next += 1;
        }
        super::Reference {
            elevation: self.elevation.step(dt),
            travel: self.travel.step(dt),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{Just, prop_oneof};

    #[test]
    fn filter_matches_closed_form_step_response() {
        // Unit step from rest: x(t) = 1 − (1 + ωt) e^{−ωt}.
        let mut f = SecondOrderFilter::new(5.0, 0.0);
        f.set_target(1.0);
        let mut t: f64 = 0.0;
        for _ in 0..100 {
            let out = f.step(0.01);
            t += 0.01;
            let exact = 1.0 - (1.0 + 5.0 * t) * (-5.0 * t).exp();
            let exact_vel = 25.0 * t * (-5.0 * t).exp();
            assert!((out.pos - exact).abs() < 1e-12, "t={t}");
            assert!((out.vel - exact_vel).abs() < 1e-12);
        }
    }

    #[test]
    fn filter_is_stable_for_large_steps() {
        let mut f = SecondOrderFilter::new(500.0, 0.0);
        f.set_target(1.0);
        for _ in 0..10 {
            let out = f.step(0.01);
            assert!(out.pos <= 1.0 + 1e-12 && out.pos >= 0.0);
        }
    }

    #[test]
    fn flight_reference_stays_within_its_limits_and_does_not_overshoot() {
        for (acc, jerk) in [(3.1, 7.5), (1.0, 0.95), (0.18, 1.8)] {
            for step in [0.01, 0.1, 0.5, 1.0, 2.1, -1.5] {
                let mut f = LimitedShaper::new(5.0, acc, jerk, 0.0);
                f.target = step;
                let mut last = f.output();
                let mut settled = None;
                for k in 0..6000 {
                    let out = f.step(0.01);
                    assert!(out.acc.abs() <= acc * (1.0 + 1e-9), "{acc} {step}: {out:?}");
                    assert!((out.acc - last.acc).abs() <= jerk * 0.01 * (1.0 + 1e-9));
                    let overshoot = out.pos * step.signum() - step.abs();
                    assert!(overshoot < 1e-9, "{step} a {acc} j {jerk}: {out:?}");
                    if settled.is_none() && (out.pos - step).abs() < 0.01 {
                        settled = Some(k);
                    }
                    last = out;
                }
                assert!((last.pos - step).abs() < 1e-6, "{step}: {last:?}");
                eprintln!("a {acc} j {jerk} step {step}: within 0.01 after {settled:?} ticks");
            }
        }
    }

    #[test]
    fn lowering_the_limits_in_flight_does_not_overshoot() {
        // The in-flight adaptation lowers the limits during a manoeuvre, at any moment.
        for at in [20, 50, 80, 110, 140] {
            for share in [0.8, 0.5, 0.2] {
                let mut f = LimitedShaper::new(5.0, 3.1, 7.5, 0.0);
                f.target = 1.0;
                let mut last = f.output();
                for k in 0..3000 {
                    if k == at {
                        f.set_limits(share * 3.1, share * 7.5);
                    }
                    last = f.step(0.01);
                    assert!(last.pos < 1.0 + 1e-9, "{at} {share} {k}: {last:?}");
                    assert!(
                        last.acc.abs() <= 3.1 * (1.0 + 1e-9),
                        "{at} {share} {k}: {last:?}"
                    );
                }
                assert!((last.pos - 1.0).abs() < 1e-6, "{at} {share}: {last:?}");
            }
        }
    }

    #[test]
    fn a_target_moved_inside_the_stopping_distance_keeps_the_acceleration_limit() {
        // With fixed limits, a new set-point ahead of the moving path but closer than it can
        // stop (a TRACK set-point, the next mission item) is braked for at the limit and
        // overshot: the acceleration limit holds, the lowered-limit braking does not act.
        for (acc, jerk) in [(3.1, 7.5), (1.03, 0.95)] {
            for (at, ahead) in [(60, 0.05), (100, 0.1), (150, 0.02)] {
                let mut f = LimitedShaper::new(5.0, acc, jerk, 0.0);
                f.target = 3.0;
                let mut last = f.output();
                for k in 0..4000 {
                    if k == at {
                        f.target = f.path.0 + ahead * f.path.1.signum();
                    }
                    let out = f.step(0.01);
                    assert!(
                        out.acc.abs() <= acc * (1.0 + 1e-9),
                        "{acc} {at} {k}: {out:?}"
                    );
                    // Reversing the path's acceleration (+a to −a) is a step of 2a into the
                    // jerk stage, which is sized for steps of a: up to twice the jerk limit.
                    assert!((out.acc - last.acc).abs() <= 2.0 * jerk * 0.01 * (1.0 + 1e-9));
                    last = out;
                }
                assert!((last.pos - f.target).abs() < 1e-6, "{acc} {at}: {last:?}");
            }
        }
    }

    #[test]
    fn limited_shaper_is_the_paper_filter_for_small_steps() {
        // Far inside the limits (and with a fast jerk stage) both follow ẍ = ω² (r − x) − 2ω ẋ.
        let mut a = SecondOrderFilter::new(5.0, 0.0);
        let mut b = LimitedShaper::new(5.0, 1e6, 1e9, 0.0);
        a.set_target(1e-3);
        b.target = 1e-3;
        for _ in 0..200 {
            let (x, y) = (a.step(0.01), b.step(0.01));
            assert!((x.pos - y.pos).abs() < 2e-5, "{x:?} {y:?}");
        }
    }

    #[test]
    fn flight_limits_follow_the_profile() {
        use crate::control::autopilot::AutopilotConfig;
        let model = heli_sim::HeliParams::default();
        let paper = FlightLimits::derive(&model, &AutopilotConfig::default(), 0.0);
        let rig = FlightLimits::derive(
            &model,
            &AutopilotConfig {
                signal_limit: 5.7,
                pitch_limit: 0.9 * 0.5585,
                rotor_min: -2.85,
                rotor_max: 2.85,
                ..Default::default()
            },
            0.0,
        );
        eprintln!("paper {paper:?}\nrig {rig:?}");
        // Within what the pitch limit allows at hover thrust (≈ 7 rad/s² on paper).
        assert!(paper.travel_acc > 1.0 && paper.travel_acc < 7.0);
        assert!(rig.travel_acc < paper.travel_acc && rig.elevation_acc < paper.elevation_acc);
        assert!(rig.elevation_acc > 0.0);
    }

    /// Travelling at full tilt while the elevation brakes at full rate: v1 drops by
    /// margin × the braking the elevation limit implies, and the tilt that keeps the travel's
    /// horizontal force, atan(v1_h tan θ_t / v1), must stay within θ_c (below the pitch limit).
    /// Before, the elevation could brake to 0.44 v1_h whatever the travel needed: under
    /// `paper` that asked for the whole 1.2 rad pitch limit, and the random missions' pitch
    /// reached 1.1 rad with the slow collective.
    #[test]
    fn elevation_braking_leaves_the_travel_its_tilt() {
        use crate::control::autopilot::AutopilotConfig;
        let model = heli_sim::HeliParams::default();
        let rig = AutopilotConfig {
            signal_limit: 5.7,
            pitch_limit: 0.9 * 0.5585,
            rotor_min: -2.85,
            rotor_max: 2.85,
            reverse_thrust: false,
            ..Default::default()
        };
        for ap in [AutopilotConfig::default(), rig] {
            for hover in [1.25, 2.2, 4.41] {
                let l = FlightLimits::derive_at(&model, &ap, 0.05, hover);
                let g = Gains::of(&model);
                let tilt_tan = l.travel_acc / (g.travel * hover);
                let v1_low = hover - l.elevation_acc / (g.elevation / FLIGHT_MARGIN);
                assert!(v1_low > 0.0, "{hover} {l:?}");
                let need = (hover * tilt_tan / v1_low).atan();
                let combined = tilt_tan.atan() * FLIGHT_PITCH_SHARE / FLIGHT_MARGIN;
                assert!(need <= combined + 1e-9, "{hover}: {need} > {combined}");
                assert!(need < ap.pitch_limit, "{hover}: {need}");
                assert!(l.elevation_acc > 0.0);
            }
        }
    }

    /// The travel jerk leaves the θ* filter its lag: halving the filter's frequency lowers
    /// the jerk limit and nothing else.
    #[test]
    fn travel_jerk_counts_the_pitch_command_filter() {
        use crate::control::autopilot::AutopilotConfig;
        let model = heli_sim::HeliParams::default();
        let fast = AutopilotConfig::default();
        let slow = AutopilotConfig {
            pitch_filter_omega: fast.pitch_filter_omega / 2.0,
            ..fast
        };
        let (a, b) = (
            FlightLimits::derive(&model, &fast, 0.0),
            FlightLimits::derive(&model, &slow, 0.0),
        );
        assert!(b.travel_jerk < a.travel_jerk);
        let same = |x: &FlightLimits| [x.elevation_acc, x.elevation_jerk, x.travel_acc];
        assert_eq!(same(&a).map(f64::to_bits), same(&b).map(f64::to_bits));
    }

    proptest::proptest! {
        /// The cached derivation equals [`FlightLimits::derive_at`] bit for bit, for hover
        /// thrusts on both sides of where the rotors' tilt limit takes over from the pitch
        /// limit (and beyond the rotors), in any order.
        #[test]
        fn hover_limits_equal_derive_at_bit_for_bit(
            hovers in proptest::collection::vec(-1.0f64..12.0, 1..60),
            pitch_limit in prop_oneof![Just(1.0), Just(0.9 * 0.5585), 0.05f64..1.5],
            rotor_max in prop_oneof![Just(2.85), Just(f64::INFINITY), 1.0f64..10.0],
            lag in prop_oneof![Just(0.0), 0.0f64..0.2],
        ) {
            use crate::control::autopilot::AutopilotConfig;
            let model = heli_sim::HeliParams::default();
            let ap = AutopilotConfig { pitch_limit, rotor_max, ..Default::default() };
            let mut cached = HoverLimits::new(&model, &ap, lag);
            for h in hovers {
                let (a, b) = (cached.at(h), FlightLimits::derive_at(&model, &ap, lag, h));
                let bits = |l: &FlightLimits| [l.elevation_acc, l.elevation_jerk, l.travel_acc, l.travel_jerk].map(f64::to_bits);
                proptest::prop_assert_eq!(bits(&a), bits(&b), "{} {:?} {:?}", h, a, b);
            }
        }
    }

    #[test]
    fn schedule_applies_steps_in_time_order() {
        let cfg = ReferenceConfig::default();
        let mut g = ReferenceGenerator::new(&cfg, 0.0, 0.0).with_schedule(vec![
            SetpointStep {
                t: 1.0,
                elevation: 0.2,
                travel: 2.0,
            },
            SetpointStep {
                t: 0.5,
                elevation: 0.1,
                travel: 1.0,
            },
        ]);
        g.step(0.0, 0.01);
        assert_eq!(g.target(), (0.0, 0.0));
        g.step(0.5, 0.01);
        assert_eq!(g.target(), (0.1, 1.0));
        g.step(1.2, 0.01);
        assert_eq!(g.target(), (0.2, 2.0));
    }
}
