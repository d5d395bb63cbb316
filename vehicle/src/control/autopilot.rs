//! The decoupling autopilot of the paper's Figure 2, eqs (2)–(6): three single-axis laws
//! produce the virtual inputs v1 (elevation), v2 (travel) and u2 (pitch); the autopilot
//! turns them into the pitch command θ* and the rotor forces F_f, F_b.

use super::kind::ControllerKind;
use super::reference::SecondOrderFilter;
use super::spec::Spec;
use super::{AxisInput, AxisLaw, Controller, ELEVATION, Fault, Limits, Observation, Output, PITCH};
use super::{RefPoint, Reference, TRAVEL};
use crate::{axes, gain};
use serde::{Deserialize, Serialize};

/// Limits and guards of the decoupling autopilot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AutopilotConfig {
    /// Saturation of each control signal v1, v2, u2, N (the paper's ±20). A design ceiling:
    /// a vehicle flying a profile uses at most what both rotors give together
    /// (`eval::run::gains_for_profile`).
    pub signal_limit: f64,
    /// Lower bound used for cos ε in eqs (5)–(6), guarding the division as cos ε → 0.
    pub cos_min: f64,
    /// Smallest |v1| used in eqs (5)–(6), N, with the sign of v1 kept: guards the division
    /// in eq. (6) at v1 = 0 (see [`guarded_collective`]).
    pub v1_min: f64,
    /// Limit on the pitch command |θ*|, rad. A design ceiling: a vehicle flying a profile with
    /// pitch stops keeps the command 10 % inside the nearer stop.
    pub pitch_limit: f64,
    /// Natural frequency of the critically damped θ* command filter, rad/s.
    pub pitch_filter_omega: f64,
    /// Time constant of the "slow collective", the low-pass of v̄1 that eq. (6) divides by, s
    /// (0: v̄1 itself, the paper's eq. 6). With a light plant v̄1 swings by more than the
    /// hover thrust in a transient, and θ* = atan(v2 / (v̄1 cos ε)) swings with it faster
    /// than the pitch loop can follow; dividing by a slow v̄1 keeps θ* off that loop, and
    /// eq. (5) still realises the vertical force v̄1 exactly while |θ*| is inside the pitch
    /// limit (the horizontal one becomes v2 · v̄1 / v̂1: a transient gain on travel within
    /// [1/2, 2], not a limit, so not reported to the travel law). docs/control.md §3.
    pub collective_tau: f64,
    /// Whether the thrust may reverse in flight (S = −1 in eq. 5 once v1 ≤ −`v1_min`; the
    /// paper's eqs 5–6). Off, S stays +1 and the floor holds v1 at `v1_min` (reported to
    /// the elevation law): on the rig, whose pitch command is limited to ±0.5 rad, a
    /// reversal flips θ* across the whole range and the pitch loop cannot follow
    /// (docs/control.md §3). A gains-file option, not a PARAM.
    pub reverse_thrust: bool,
    /// Smallest rotor force the autopilot commands, N (−∞ when unlimited). The plant's, never
    /// a gain: not in gains files, set from the profile's rotors.
    #[serde(skip)]
    pub rotor_min: f64,
    /// Largest rotor force the autopilot commands, N (+∞ when unlimited); like `rotor_min`.
    #[serde(skip)]
    pub rotor_max: f64,
}

impl Default for AutopilotConfig {
    fn default() -> Self {
        Self {
            signal_limit: 20.0,
            cos_min: 0.2,
            v1_min: 0.5,
            pitch_limit: 1.2,
            pitch_filter_omega: 40.0,
            collective_tau: 0.0,
            reverse_thrust: true,
            rotor_min: f64::NEG_INFINITY,
            rotor_max: f64::INFINITY,
        }
    }
}

impl AutopilotConfig {
    /// The spec rows (control::spec) of the limits every decoupled controller shares: PARAM
    /// `AP_<suffix>`. Not tuned (no row has a search range): the tuner flies them as
    /// configured. The rotor limits are the plant's, not rows.
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        gain!(signal_limit, "N", Positive, "saturation of v1, v2, u2").param("SIG_LIM", 0.1, 1000.0),
        gain!(cos_min, "", Positive, "lower bound on cos(epsilon) in eqs (5)-(6)"),
        gain!(v1_min, "N", Positive, "smallest |v1| in eqs (5)-(6)"),
        gain!(pitch_limit, "rad", Positive, "limit on the pitch command |theta*|").param("PITCH_LIM", 0.01, 1.5),
        gain!(pitch_filter_omega, "rad/s", Positive, "pitch command filter natural frequency").param("PITCH_WN", 1.0, 500.0),
        gain!(collective_tau, "s", NonNegative, "time constant of the slow collective eq (6) divides by (0 = v1 itself)").param("V1_TAU", 0.0, 10.0),
    ]).checked(|a| {
        // The row's rule says > 0; a pitch command is an angle in (0, π/2) (eq. 6 is an
        // atan, and the flight limits' tan(margin · limit) turns negative beyond π/1.4).
        if a.cos_min > 1.0 {
            Err(format!("cos_min must be <= 1 (a bound on a cosine), got {}", a.cos_min))
        } else if a.pitch_limit >= std::f64::consts::FRAC_PI_2 {
            Err(format!("pitch_limit must be in (0, pi/2) rad, got {}", a.pitch_limit))
        } else {
            Ok(())
        }
    });
}

axes!(AutopilotConfig => AutopilotConfig::SPEC);

/// The sign S of eq. (5) with hysteresis: +1 once v1 ≥ `v1_min`, −1 once v1 ≤ −`v1_min`,
/// else `previous` (the sign in use). Reversing the thrust flips θ* (see
/// [`unlimited_pitch_command`]); without the band, a v1 hovering about 0 would flip the pitch
/// command every tick.
pub fn collective_sign(v1: f64, v1_min: f64, previous: f64) -> f64 {
    let negative = v1 <= -v1_min || (v1 < v1_min && previous < 0.0);
    if negative { -1.0 } else { 1.0 }
}

/// The v1 that eqs (5)–(6) realise for the thrust sign `sign` (±1, from [`collective_sign`]):
/// S · max(S v1, `v1_min`). The floor guards the division in eq. (6); using this one value
/// with its sign in both equations is what makes them agree.
pub fn guarded_collective(v1: f64, v1_min: f64, sign: f64) -> f64 {
    let s = if sign < 0.0 { -1.0 } else { 1.0 };
    s * (s * v1).max(v1_min)
}

/// Eq. (5): u1 = S · √(v1² + v2² / cos² ε), S = `sign`, for the guarded v1 of
/// [`guarded_collective`] and cos ε ≥ `cos_min`. (Test-only: the autopilot computes cos ε
/// once per tick and uses the `_at` forms; the tests check the equations in this shape.)
#[cfg(test)]
pub fn total_thrust(v1: f64, v2: f64, elevation: f64, sign: f64, cfg: &AutopilotConfig) -> f64 {
    thrust_at(v1, v2, guarded_cos(elevation, cfg), sign, cfg)
}

/// cos ε, at least `cos_min`: what eqs (5) and (6) divide by (test-only: [`Decoupled`]
/// takes cos ε from the observation).
#[cfg(test)]
fn guarded_cos(elevation: f64, cfg: &AutopilotConfig) -> f64 {
    elevation.cos().max(cfg.cos_min)
}

/// [`total_thrust`] given [`guarded_cos`] `c`.
fn thrust_at(v1: f64, v2: f64, c: f64, sign: f64, cfg: &AutopilotConfig) -> f64 {
    let v1 = guarded_collective(v1, cfg.v1_min, sign);
    v1.signum() * (v1 * v1 + (v2 / c).powi(2)).sqrt()
}

/// Eq. (6) before the pitch limit: θ* = atan(v2 / (v1 cos ε)) for the guarded v1 of
/// [`guarded_collective`], cos ε ≥ `cos_min`.
///
/// With the sign of v1 kept, eqs (2), (5) and (6) are consistent for either sign: v1 =
/// cos θ* u1 and v2 = cos ε sin θ* u1 hold exactly. For v1 < 0 (reverse thrust: a plant that
/// needs net downward force, or a hard descent) θ* has the sign opposite to v2, since the
/// tilted thrust then points down; flooring v1 at a positive value there (as this function
/// once did) kept θ* with v2's sign while u1 < 0 and so produced −v2: positive feedback on
/// travel. (Test-only, as [`total_thrust`].)
#[cfg(test)]
pub fn unlimited_pitch_command(
    v1: f64,
    v2: f64,
    elevation: f64,
    sign: f64,
    cfg: &AutopilotConfig,
) -> f64 {
    pitch_at(v1, v2, guarded_cos(elevation, cfg), sign, cfg)
}

/// [`unlimited_pitch_command`] given [`guarded_cos`] `c`.
fn pitch_at(v1: f64, v2: f64, c: f64, sign: f64, cfg: &AutopilotConfig) -> f64 {
    (v2 / (guarded_collective(v1, cfg.v1_min, sign) * c)).atan()
}

/// Eq. (6) limited to ±`pitch_limit` (see [`unlimited_pitch_command`]; test-only).
#[cfg(test)]
pub fn pitch_command(v1: f64, v2: f64, elevation: f64, sign: f64, cfg: &AutopilotConfig) -> f64 {
    unlimited_pitch_command(v1, v2, elevation, sign, cfg).clamp(-cfg.pitch_limit, cfg.pitch_limit)
}

/// Rotor forces from u1 = F_f + F_b and u2 = F_f − F_b (below eq. 1).
pub fn rotor_forces(u1: f64, u2: f64) -> (f64, f64) {
    ((u1 + u2) / 2.0, (u1 - u2) / 2.0)
}

/// Rotor forces clamped to [`lo`, `hi`], with the limits this put on the collective
/// u1 = F_f + F_b and on the differential u2 = F_f − F_b (the first and second element).
pub fn clamp_rotors(front: f64, back: f64, lo: f64, hi: f64) -> ((f64, f64), [Limits; 2]) {
    let (f_hi, f_lo, b_hi, b_lo) = (front > hi, front < lo, back > hi, back < lo);
    let collective = Limits {
        upper: f_hi || b_hi,
        lower: f_lo || b_lo,
    };
    let differential = Limits {
        upper: f_hi || b_lo,
        lower: f_lo || b_hi,
    };
    (
        (front.clamp(lo, hi), back.clamp(lo, hi)),
        [collective, differential],
    )
}

/// What the autopilot does with one tick's v1, v2, u2 (already saturated at the signal
/// limit): the pitch command, the rotor forces, and which limits each law met on the way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// θ* of eq. (6) after the pitch limit, before the command filter, rad.
    pub pitch_command: f64,
    /// Rotor forces after their limits, N.
    pub front: f64,
    /// Back rotor force, N.
    pub back: f64,
    /// Limits met by v1, u2 and v2 (ε, θ, ψ order) in the autopilot (not the signal limit).
    pub limits: [Limits; 3],
}

/// Eqs (5)–(6), the pitch limit and the rotor limits, reporting every active limit:
/// - v1: the floor of [`guarded_collective`] (realised above the requested v1: `lower`,
///   below: `upper`), and the collective's rotor limits (v1 = cos θ* u1 moves with u1);
/// - v2: the pitch-command limit (|v2| realised smaller) and the collective's rotor limits
///   seen through sgn θ* (v2 = cos ε sin θ* u1);
/// - u2: the differential's rotor limits.
///
/// Test-only, as [`total_thrust`]: [`Decoupled`] calls `allocate_at`.
#[cfg(test)]
pub fn allocate(
    [v1, v2, u2]: [f64; 3],
    elevation: f64,
    sign: f64,
    cfg: &AutopilotConfig,
) -> Allocation {
    let c = guarded_cos(elevation, cfg);
    allocate_at([v1, v2, u2], c, pitch_at(v1, v2, c, sign, cfg), sign, cfg)
}

/// [`allocate`] given [`guarded_cos`] `c` and the unlimited pitch command `theta_free` of
/// the same v1, v2, ε and sign (computed once per tick by [`Decoupled`]).
fn allocate_at(
    [v1, v2, u2]: [f64; 3],
    c: f64,
    theta_free: f64,
    sign: f64,
    cfg: &AutopilotConfig,
) -> Allocation {
    let theta = theta_free.clamp(-cfg.pitch_limit, cfg.pitch_limit);
    let u1 = thrust_at(v1, v2, c, sign, cfg);
    let realised_v1 = guarded_collective(v1, cfg.v1_min, sign);
    let (f, b) = rotor_forces(u1, u2);
    let ((front, back), [collective, differential]) =
        clamp_rotors(f, b, cfg.rotor_min, cfg.rotor_max);
    let floor = Limits {
        lower: realised_v1 > v1,
        upper: realised_v1 < v1,
    };
    let pitch_limit = Limits {
        upper: theta_free.abs() > cfg.pitch_limit && v2 > 0.0,
        lower: theta_free.abs() > cfg.pitch_limit && v2 < 0.0,
    };
    Allocation {
        pitch_command: theta,
        front,
        back,
        limits: [
            floor.union(collective),
            differential,
            pitch_limit.union(collective.through(theta)),
        ],
    }
}

/// How far the slow collective v̂1 may be from v̄1, as a factor: the transient travel gain
/// v̄1 / v̂1 of the slow collective stays within [1/2, 2]. Unbounded, a thrust reversal at
/// start-up restarted v̂1 at the 0.5 N floor while |v̄1| grew to 5 N: a travel gain of 10
/// that `asmc`'s switching term turned into a run-away
/// (`travel_stays_controlled_when_the_plant_needs_reverse_thrust`).
pub const SLOW_COLLECTIVE_RANGE: f64 = 2.0;

/// A [`Controller`] made of three [`AxisLaw`]s behind the decoupling autopilot.
pub struct Decoupled {
    kind: ControllerKind,
    cfg: AutopilotConfig,
    elevation: Box<dyn AxisLaw>,
    pitch: Box<dyn AxisLaw>,
    travel: Box<dyn AxisLaw>,
    pitch_filter: SecondOrderFilter,
    last_good: (f64, f64),
    /// The sign S of eq. (5) in use (hysteresis, see [`collective_sign`]).
    thrust_sign: f64,
    /// The slow collective: the low-pass of v̄1 eq. (6) divides by (`collective_tau` > 0;
    /// `None` until the first tick after `new`, `reset` or `handover`, which starts it at v̄1).
    slow_v1: Option<f64>,
    /// The slow collective's step 1 − e^{−dt/τ} for the bits of the last dt.
    slow_step: (u64, f64),
}

impl std::fmt::Debug for Decoupled {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Decoupled")
            .field("kind", &self.kind)
            .field("cfg", &self.cfg)
            .finish()
    }
}

impl Decoupled {
    /// Assemble a controller from its elevation, pitch and travel laws.
    pub fn new(
        kind: ControllerKind,
        cfg: AutopilotConfig,
        elevation: Box<dyn AxisLaw>,
        pitch: Box<dyn AxisLaw>,
        travel: Box<dyn AxisLaw>,
    ) -> Self {
        Self {
            kind,
            cfg,
            elevation,
            pitch,
            travel,
            pitch_filter: SecondOrderFilter::new(cfg.pitch_filter_omega, 0.0),
            last_good: (0.0, 0.0),
            thrust_sign: 1.0,
            slow_v1: None,
            slow_step: (f64::NAN.to_bits(), 0.0),
        }
    }

    /// The v̄1 that eq. (6) divides by: v̄1 itself without the slow collective, else its
    /// first-order low-pass (exact for v̄1 held over `dt`), restarted at v̄1 when the thrust
    /// sign changes, held within a factor [`SLOW_COLLECTIVE_RANGE`] of v̄1, and floored like
    /// v̄1 (see [`guarded_collective`]).
    fn pitch_collective(&mut self, v1_bar: f64, sign: f64, dt: f64) -> f64 {
        let tau = self.cfg.collective_tau;
        if tau <= 0.0 {
            return v1_bar;
        }
        if self.slow_step.0 != dt.to_bits() {
            self.slow_step = (dt.to_bits(), 1.0 - (-dt / tau).exp());
        }
        let slow = match self.slow_v1 {
            Some(s) if s * sign > 0.0 && s.is_finite() => s + self.slow_step.1 * (v1_bar - s),
            _ => v1_bar,
        };
        // Within a factor SLOW_COLLECTIVE_RANGE of v̄1 (both have the sign S), so the
        // transient travel gain v̄1 / v̂1 stays within [1/2, 2].
        let m = v1_bar.abs();
        let slow = (slow * sign).clamp(m / SLOW_COLLECTIVE_RANGE, m * SLOW_COLLECTIVE_RANGE) * sign;
        let slow = guarded_collective(slow, self.cfg.v1_min, sign);
        self.slow_v1 = Some(slow);
        slow
    }
}

fn saturate(v: f64, limit: f64) -> f64 {
    v.clamp(-limit, limit)
}

fn axis_input(obs: &Observation, axis: usize, reference: RefPoint) -> AxisInput {
    AxisInput {
        e: obs.angles[axis] - reference.pos,
        de: obs.rates[axis] - reference.vel,
        reference,
        x: obs.angles[axis],
        elevation: obs.angles[ELEVATION],
        cos_elevation: obs.cos_elevation,
    }
}

impl Controller for Decoupled {
    fn update(&mut self, obs: &Observation, reference: &Reference, dt: f64) -> Output {
        let lim = self.cfg.signal_limit;
        let in_e = axis_input(obs, ELEVATION, reference.elevation);
        let raw_v1 = self.elevation.update(&in_e, dt);
        let v1 = saturate(raw_v1, lim);
        let in_t = axis_input(obs, TRAVEL, reference.travel);
        let raw_v2 = self.travel.update(&in_t, dt);
        let v2 = saturate(raw_v2, lim);

        // Eq. (6) through the command filter, which also supplies θ̇* and θ̈*.
        if self.cfg.reverse_thrust {
            self.thrust_sign = collective_sign(v1, self.cfg.v1_min, self.thrust_sign);
        }
        let sign = self.thrust_sign;
        // cos ε and θ* once for the tick: the pitch command here and eqs (5)–(6) below.
        let c = obs.cos_elevation.max(self.cfg.cos_min);
        let v1_bar = guarded_collective(v1, self.cfg.v1_min, sign);
        let v1_pitch = self.pitch_collective(v1_bar, sign, dt);
        let theta_free = pitch_at(v1_pitch, v2, c, sign, &self.cfg);
        self.pitch_filter
            .set_target(theta_free.clamp(-self.cfg.pitch_limit, self.cfg.pitch_limit));
        let pitch_ref = self.pitch_filter.step(dt);
        let in_p = axis_input(obs, PITCH, pitch_ref);
        let raw_u2 = self.pitch.update(&in_p, dt);
        let u2 = saturate(raw_u2, lim);

        // Eq. (5) and the rotor limits. Anti-windup: each law is told which limits its
        // output met (signal saturation, the v1 floor, the pitch limit, the rotors).
        // With the slow collective, u1 of eq. (5) keeps the vertical force v̄1 exact at θ*
        // and the horizontal one becomes v2 · v̄1 / v̂1 (a transient gain on travel).
        let v2_thrust = if self.cfg.collective_tau > 0.0 {
            v2 * v1_bar / v1_pitch
        } else {
            v2
        };
        let a = allocate_at([v1, v2_thrust, u2], c, theta_free, sign, &self.cfg);
        let (front, back) = (a.front, a.back);
        let limits = [
            Limits::of_saturation(raw_v1, lim).union(a.limits[ELEVATION]),
            Limits::of_saturation(raw_u2, lim).union(a.limits[PITCH]),
            Limits::of_saturation(raw_v2, lim).union(a.limits[TRAVEL]),
        ];
        self.elevation.applied(limits[ELEVATION]);
        self.pitch.applied(limits[PITCH]);
        self.travel.applied(limits[TRAVEL]);

        let mut out = Output {
            front,
            back,
            v1,
            v2,
            u2,
            pitch_ref,
            errors: [in_e.e, in_p.e, in_t.e],
            fault: None,
            limits,
        };
        if [front, back, v1, v2, u2].iter().all(|v| v.is_finite()) {
            self.last_good = (front, back);
        } else {
            // Safe output: the last finite rotor forces; the laws start again from scratch.
            self.reset();
            (out.front, out.back) = self.last_good;
            (out.v1, out.v2, out.u2) = (0.0, 0.0, 0.0);
            out.fault = Some(Fault::NonFinite);
        }
        out
    }

    fn reset(&mut self) {
        self.elevation.reset();
        self.pitch.reset();
        self.travel.reset();
        self.pitch_filter.reset(0.0);
        self.thrust_sign = 1.0;
        self.slow_v1 = None;
    }

    fn handover(&mut self, last: &Output, obs: &Observation, reference: &Reference) {
        self.elevation
            .preset(&axis_input(obs, ELEVATION, reference.elevation), last.v1);
        self.travel
            .preset(&axis_input(obs, TRAVEL, reference.travel), last.v2);
        self.pitch_filter = SecondOrderFilter::new(self.cfg.pitch_filter_omega, last.pitch_ref.pos);
        self.pitch
            .preset(&axis_input(obs, PITCH, last.pitch_ref), last.u2);
        self.last_good = (last.front, last.back);
        self.thrust_sign = if self.cfg.reverse_thrust && last.front + last.back < 0.0 {
            -1.0
        } else {
            1.0
        };
        self.slow_v1 = None;
    }

    /// Axis by axis in the ε, θ, ψ order of the angles
    /// (`heli_protocol::telemetry::weights::WEIGHT_AXES`).
    fn weights(&self) -> Vec<f64> {
        let mut w = self.elevation.weights();
        w.extend(self.pitch.weights());
        w.extend(self.travel.weights());
        w
    }

    fn weight_axes(&self) -> [usize; 3] {
        [&self.elevation, &self.pitch, &self.travel].map(|law| law.weights().len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thrust_and_pitch_command_invert_eq_2() {
        // Pick u1, θ, ε; compute v1, v2 by eq. (2); eqs (5)-(6) must give u1 and θ back,
        // for either sign of u1 (reverse thrust included).
        let cfg = AutopilotConfig::default();
        let cases = [
            (4.4, 0.1, 0.2),
            (6.0, -0.3, -0.4),
            (3.0, 0.0, 0.9),
            (-4.0, 0.3, 0.1),
        ];
        for (u1, theta, eps) in cases {
            let v1 = f64::cos(theta) * u1;
            let v2 = f64::cos(eps) * f64::sin(theta) * u1;
            let sign = collective_sign(v1, cfg.v1_min, 1.0);
            assert!((total_thrust(v1, v2, eps, sign, &cfg) - u1).abs() < 1e-12);
            assert!((pitch_command(v1, v2, eps, sign, &cfg) - theta).abs() < 1e-12);
        }
    }

    #[test]
    fn reverse_thrust_keeps_travel_feedback_negative() {
        // The eq. 6 defect: with v1 < 0 the realised v2 = cos ε sin θ* u1 must still have the
        // sign of the requested v2, down to the floor |v1| = v1_min and at v1 = 0.
        let cfg = AutopilotConfig::default();
        for previous in [-1.0, 1.0] {
            for v1 in [-5.0, -0.6, -0.3, -1e-9, 0.0, 0.2, 4.0] {
                let sign = collective_sign(v1, cfg.v1_min, previous);
                for v2 in [-2.0, -0.1, 0.1, 2.0] {
                    let eps = 0.2;
                    let u1 = total_thrust(v1, v2, eps, sign, &cfg);
                    let theta = pitch_command(v1, v2, eps, sign, &cfg);
                    let realised = eps.cos() * theta.sin() * u1;
                    assert!(realised * v2 > 0.0, "v1 {v1} v2 {v2}: realised {realised}");
                    // Inside the pitch limit v1 is realised too (the guarded value).
                    let free = unlimited_pitch_command(v1, v2, eps, sign, &cfg);
                    let v1_realised = theta.cos() * u1;
                    let expected = guarded_collective(v1, cfg.v1_min, sign);
                    if free.abs() < cfg.pitch_limit {
                        assert!(
                            (v1_realised - expected).abs() < 1e-9,
                            "v1 {v1}: {v1_realised}"
                        );
                    }
                }
            }
        }
        // Hysteresis: inside the band the sign in use is kept.
        assert!(collective_sign(-0.3, 0.5, 1.0) > 0.0 && collective_sign(0.3, 0.5, -1.0) < 0.0);
    }

    #[test]
    fn guards_keep_outputs_finite() {
        let cfg = AutopilotConfig::default();
        let eps = std::f64::consts::FRAC_PI_2;
        assert!(total_thrust(1.0, 1.0, eps, 1.0, &cfg).is_finite());
        assert!((total_thrust(0.0, 0.0, 0.0, 1.0, &cfg) - cfg.v1_min).abs() < 1e-12);
        let th = pitch_command(0.0, 5.0, 0.0, 1.0, &cfg);
        assert!(th.is_finite() && th.abs() <= cfg.pitch_limit);
    }

    #[test]
    fn saturation_is_reported_by_flags_not_rebuilt_from_rotor_forces() {
        // The anti-windup defect: (u1 + u2)/2 − (u1 − u2)/2 is not u2 in floating point for
        // many pairs, and comparing such rebuilt values exactly reported saturation on
        // ≈ 48 % of the nominal it2 run's pitch ticks. Unlimited rotors: nothing is reported.
        let cfg = AutopilotConfig::default();
        let mut inexact = 0;
        for i in 0..1000 {
            let (v1, v2, u2) = (
                4.0 + 0.013 * i as f64,
                0.3 - 0.0007 * i as f64,
                0.1 * (i as f64).sin(),
            );
            let a = allocate([v1, v2, u2], 0.1, 1.0, &cfg);
            inexact += usize::from((a.front - a.back - u2).abs() > 0.0);
            assert_eq!(a.limits, [Limits::FREE; 3], "v1 {v1} v2 {v2} u2 {u2}");
        }
        assert!(
            inexact > 100,
            "the round trip is inexact for many pairs: {inexact}"
        );
        // Rotor limits: a collective beyond the maximum limits v1 from above; a large u2
        // pushes the front rotor over its maximum and the back under its minimum.
        let rig = AutopilotConfig {
            rotor_min: 0.0,
            rotor_max: 2.85,
            ..cfg
        };
        let a = allocate([7.0, 0.0, 0.0], 0.0, 1.0, &rig);
        assert!(a.limits[ELEVATION].upper && !a.limits[ELEVATION].lower);
        assert!(a.limits[PITCH].upper && a.limits[PITCH].lower);
        let a = allocate([4.0, 0.0, 5.0], 0.0, 1.0, &rig);
        assert!(a.limits[PITCH].upper && !a.limits[PITCH].lower);
        // The pitch limit caps |v2|: upper for v2 > 0, lower for v2 < 0.
        let a = allocate([4.0, 50.0, 0.0], 0.0, 1.0, &cfg);
        assert!(a.limits[TRAVEL].upper && !a.limits[TRAVEL].lower);
        let a = allocate([4.0, -50.0, 0.0], 0.0, 1.0, &cfg);
        assert!(a.limits[TRAVEL].lower && !a.limits[TRAVEL].upper);
        // The floor on v1 holds a small positive v1 up.
        assert!(allocate([0.1, 0.0, 0.0], 0.0, 1.0, &cfg).limits[ELEVATION].lower);
    }

    /// An axis law that returns whatever its cell holds.
    struct Scripted(std::sync::Arc<std::sync::Mutex<f64>>);

    impl AxisLaw for Scripted {
        fn update(&mut self, _input: &AxisInput, _dt: f64) -> f64 {
            self.0.lock().map_or(0.0, |v| *v)
        }
        fn reset(&mut self) {}
    }

    fn scripted(cfg: AutopilotConfig) -> (Decoupled, [std::sync::Arc<std::sync::Mutex<f64>>; 3]) {
        let cells = [(); 3].map(|_| std::sync::Arc::new(std::sync::Mutex::new(0.0)));
        let law = |i: usize| Box::new(Scripted(cells[i].clone())) as Box<dyn AxisLaw>;
        let c = Decoupled::new(ControllerKind::Pid, cfg, law(0), law(1), law(2));
        (c, cells)
    }

    /// Make the scripted elevation and travel laws return v1 and v2 (u2 = 0).
    fn set(cells: &[std::sync::Arc<std::sync::Mutex<f64>>; 3], v1: f64, v2: f64) {
        for (cell, v) in cells.iter().zip([v1, 0.0, v2]) {
            if let Ok(mut c) = cell.lock() {
                *c = v;
            }
        }
    }

    #[test]
    fn slow_collective_keeps_the_pitch_command_through_a_collective_drop() {
        // A light plant's v1 dropping from 2 N to 0.6 N in one tick: eq. (6) on v1 itself
        // moves θ* from atan(1/2) to atan(1/0.6) at once; on the slow collective it moves
        // less, and the vertical force cos θ* u1 is still exactly the requested v1.
        let obs = Observation::default();
        let reference = Reference::default();
        let dt = 0.01;
        let mut commands = Vec::new();
        for tau in [0.0, 0.5] {
            let cfg = AutopilotConfig {
                collective_tau: tau,
                ..AutopilotConfig::default()
            };
            let (mut c, cells) = scripted(cfg);
            set(&cells, 2.0, 1.0);
            for _ in 0..200 {
                c.update(&obs, &reference, dt);
            }
            set(&cells, 0.6, 1.0);
            let out = c.update(&obs, &reference, dt);
            let theta = c.pitch_filter.target();
            let u1 = out.front + out.back;
            assert!(
                (theta.cos() * u1 - 0.6).abs() < 1e-9,
                "tau {tau}: vertical {}",
                theta.cos() * u1
            );
            commands.push(theta);
        }
        assert!(
            (commands[0] - (1.0f64 / 0.6).atan()).abs() < 1e-9,
            "{commands:?}"
        );
        // The low-pass alone is still at 2 − 1.4 (1 − e^{−0.02}) ≈ 1.97 N; v̂1 is held within a
        // factor 2 of v̄1, so at 1.2 N: θ* = atan(1 / 1.2) = 0.69 rad instead of 1.03.
        let slow = (1.0f64 / (0.6 * SLOW_COLLECTIVE_RANGE)).atan();
        assert!((commands[1] - slow).abs() < 1e-9, "{commands:?}");
        assert!(commands[1] < commands[0] - 0.3, "{commands:?}");
    }

    #[test]
    fn slow_collective_follows_its_low_pass_inside_the_bound_and_restarts() {
        let (obs, reference) = (Observation::default(), Reference::default());
        let cfg = AutopilotConfig {
            collective_tau: 0.5,
            ..AutopilotConfig::default()
        };
        let (mut c, cells) = scripted(cfg);
        set(&cells, 2.0, 1.0);
        c.update(&obs, &reference, 0.01);
        // 2 N → 1.5 N stays inside the factor-2 bound: one step of the exact low-pass.
        set(&cells, 1.5, 1.0);
        c.update(&obs, &reference, 0.02);
        let expected = 2.0 - 0.5 * (1.0 - (-0.02f64 / 0.5).exp());
        assert!(
            (c.slow_v1.unwrap_or(f64::NAN) - expected).abs() < 1e-12,
            "{:?}",
            c.slow_v1
        );
        // A new dt is a new step.
        c.update(&obs, &reference, 0.01);
        let expected = expected + (1.0 - (-0.01f64 / 0.5).exp()) * (1.5 - expected);
        assert!(
            (c.slow_v1.unwrap_or(f64::NAN) - expected).abs() < 1e-12,
            "{:?}",
            c.slow_v1
        );
        // A thrust reversal restarts it at v̄1; so do reset and handover.
        set(&cells, -3.0, 1.0);
        c.update(&obs, &reference, 0.01);
        assert_eq!(c.slow_v1.map(f64::to_bits), Some((-3.0f64).to_bits()));
        c.reset();
        assert!(c.slow_v1.is_none());
        c.update(&obs, &reference, 0.01);
        let last = c.update(&obs, &reference, 0.01);
        c.handover(&last, &obs, &reference);
        assert!(c.slow_v1.is_none());
    }

    #[test]
    fn without_reverse_thrust_a_negative_v1_is_floored_and_the_pitch_command_keeps_its_sign() {
        let (obs, reference) = (Observation::default(), Reference::default());
        for reverse in [true, false] {
            let cfg = AutopilotConfig {
                reverse_thrust: reverse,
                ..AutopilotConfig::default()
            };
            let (mut c, cells) = scripted(cfg);
            set(&cells, 3.0, 1.0);
            c.update(&obs, &reference, 0.01);
            set(&cells, -2.0, 1.0);
            let out = c.update(&obs, &reference, 0.01);
            let theta = c.pitch_filter.target();
            if reverse {
                assert!(theta < 0.0 && out.front + out.back < 0.0, "{theta} {out:?}");
            } else {
                assert!(theta > 0.0 && out.front + out.back > 0.0, "{theta} {out:?}");
                assert!((theta.cos() * (out.front + out.back) - cfg.v1_min).abs() < 1e-9);
                assert!(out.limits[ELEVATION].lower, "{:?}", out.limits);
                // A handover from a controller that was reversing keeps S = +1.
                let reversing = Output {
                    front: -1.0,
                    back: -1.0,
                    ..out
                };
                c.handover(&reversing, &obs, &reference);
                assert!(c.thrust_sign > 0.0);
            }
        }
    }

    #[test]
    fn rotor_split_sums() {
        let (f, b) = rotor_forces(5.0, 1.0);
        assert!((f + b - 5.0).abs() < 1e-15 && (f - b - 1.0).abs() < 1e-15);
    }
}
