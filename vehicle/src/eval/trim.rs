//! Is a plant flyable at all? The steady-state trim of eqs (1a)–(1c) at a set-point, and the
//! feasibility test the Monte Carlo study applies to every draw before flying it, so that
//! physically impossible plants are not counted against any controller.
//!
//! At rest at elevation ε with persistent acceleration disturbances d = (d_ε, d_θ, d_ψ),
//! eqs (1a)–(1c) with the virtual inputs of eq. (2) give
//! v1 = −(G cos ε + J_ε d_ε) / L_a, v2 = −J_ψ d_ψ / L_a, u2 = −J_θ d_θ / L_h, the pitch
//! θ = atan(v2 / (v1 cos ε)) (eq. 6 with S = sgn v1 of eq. 5), u1 = v1 / cos θ and the rotor
//! forces F_f = (u1 + u2) / 2, F_b = (u1 − u2) / 2.

use crate::control::autopilot::AutopilotConfig;
use crate::control::reference::FlightLimits;
use heli_sim::{DisturbanceKind, HeliParams, Profile, Scenario};
use serde::Serialize;

/// The steady state holding a set-point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim {
    /// v1 = cos θ u1, N (eq. 2a).
    pub v1: f64,
    /// v2 = cos ε sin θ u1, N (eq. 2b).
    pub v2: f64,
    /// u2 = F_f − F_b, N.
    pub u2: f64,
    /// Pitch, rad.
    pub pitch: f64,
    /// Front and back rotor forces, N.
    pub rotors: (f64, f64),
}

/// The trim of plant `p` at elevation `elevation` against persistent disturbances `d`
/// (rad/s² on ε, θ, ψ). See the module doc for the equations.
pub fn trim(p: &HeliParams, elevation: f64, d: [f64; 3]) -> Trim {
    let cos_eps = elevation.cos();
    let v1 = -(p.gravity_torque() * cos_eps + p.j_elevation * d[0]) / p.l_a;
    let v2 = -p.j_travel * d[2] / p.l_a;
    let u2 = -p.j_pitch * d[1] / p.l_h;
    let den = v1 * cos_eps;
    let pitch = if den.abs() > 0.0 {
        (v2 / den).atan()
    } else {
        std::f64::consts::FRAC_PI_2.copysign(v2)
    };
    let u1 = v1 / pitch.cos();
    Trim {
        v1,
        v2,
        u2,
        pitch,
        rotors: ((u1 + u2) / 2.0, (u1 - u2) / 2.0),
    }
}

/// The margins a draw must keep to be called feasible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// Smallest trim v1, N: below it the plant needs (nearly) net downward thrust, which no
    /// decoupled controller's eq. 6 guard can fly (docs/control.md §3).
    pub v1_min: f64,
    /// Share of each limit (rotor forces, the autopilot's ±signal limit on v1, v2, u2) the trim
    /// may use.
    pub limit_share: f64,
    /// Share of the pitch envelope (the nearer pitch stop, or the autopilot's pitch command
    /// limit without stops) the trim pitch may use.
    pub pitch_share: f64,
}

impl Default for Margins {
    fn default() -> Self {
        Self {
            v1_min: 0.5,
            limit_share: 0.9,
            pitch_share: 0.9,
        }
    }
}

/// Why a draw is infeasible; several may hold at once.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Infeasible {
    /// A set-point's trim v1 is below [`Margins::v1_min`].
    pub v1: bool,
    /// A trim rotor force, or v1, v2, u2, beyond its share of the limit.
    pub limits: bool,
    /// A trim pitch beyond its share of the pitch envelope.
    pub pitch: bool,
    /// The rotors cannot lift the helicopter off the table it starts on.
    pub lift_off: bool,
    /// The trim holds, but following the flight reference's largest travel acceleration
    /// against the travel disturbance needs a pitch beyond its share of the envelope at the
    /// trim thrust: the plant cannot fly the reference it is given (derived from the nominal
    /// plant, and with the in-flight adaptation scaled for the plant's hover thrust, not for
    /// its arms and inertias). Such a draw is still flown, but counted apart.
    #[serde(default)]
    pub reference: bool,
}

impl Infeasible {
    /// Whether any reason holds.
    pub fn any(&self) -> bool {
        self.at_trim() || self.reference
    }

    /// Whether a reason other than [`Infeasible::reference`] holds: the set-point itself
    /// cannot be held.
    pub fn at_trim(&self) -> bool {
        self.v1 || self.limits || self.pitch || self.lift_off
    }
}

/// What the feasibility test needs of the flight besides the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Rotor force limits, N.
    pub thrust: (f64, f64),
    /// The autopilot's ±limit on v1, v2, u2, N.
    pub signal_limit: f64,
    /// Largest |pitch|: the nearer stop, else the autopilot's pitch command limit, rad.
    pub pitch: f64,
    /// Elevation of the table the helicopter starts on, if it starts on one, rad.
    pub table: Option<f64>,
    /// What the flight reference asks for; `None` for the paper's unlimited reference (no
    /// reference test: its 1 rad step asks more than the nominal plant can give).
    pub reference: Option<ReferenceDemand>,
}

/// The flight reference a draw is asked to follow, for the reference test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceDemand {
    /// The configured limits (derived on the nominal model for the profile).
    pub limits: FlightLimits,
    /// The autopilot limits they were derived with.
    pub autopilot: AutopilotConfig,
    /// Whether the pilot scales the limits with its in-flight hover-thrust estimate
    /// (`reference.hover`, docs/control.md §2).
    pub adaptive: bool,
}

impl ReferenceDemand {
    /// The largest travel acceleration the reference asks a plant of hover thrust `hover` (N,
    /// the v1 / cos ε of its trim) for, rad/s²: the configured limit, or with the adaptation
    /// the limit scaled for `hover` ([`FlightLimits::scaled_for_hover`]: the value the
    /// estimate converges to at that trim).
    pub fn travel_acc(&self, hover: f64) -> f64 {
        if !self.adaptive {
            return self.limits.travel_acc;
        }
        let model = HeliParams::default();
        let nominal = -model.gravity_torque() / model.l_a;
        self.limits
            .scaled_for_hover(hover, nominal, &model, &self.autopilot)
            .travel_acc
    }
}

impl Envelope {
    /// The envelope of `profile` flown with `autopilot`, the limits
    /// [`gains_for_profile`](super::run::gains_for_profile) gives for it (its pitch command
    /// limit is used only without pitch stops).
    pub fn of(profile: &Profile, autopilot: &AutopilotConfig) -> Self {
        let stops = profile.stops.as_ref();
        Self {
            thrust: (profile.rotors.thrust_min, profile.rotors.thrust_max),
            signal_limit: autopilot.signal_limit,
            pitch: stops.map_or(autopilot.pitch_limit, |s| (-s.pitch_min).min(s.pitch_max)),
            table: stops
                .filter(|s| profile.initial[0] <= s.elevation_min + 1e-9)
                .map(|s| s.elevation_min),
            reference: None,
        }
    }
}

/// The sets of persistent acceleration disturbances (summed per axis) that act together at some
/// moment of `scenario`: none, then each onset in time order adding its disturbance (they start
/// at different times, so a plant can meet the travel disturbance before an elevation
/// disturbance changes the thrust it hovers with; testing only "all or none" missed that).
pub fn disturbance_stages(scenario: &Scenario) -> Vec<[f64; 3]> {
    let mut steps: Vec<(f64, usize, f64)> = scenario
        .disturbances
        .iter()
        .filter_map(|x| match x.kind {
            DisturbanceKind::Acceleration {
                magnitude,
                duration: None,
            } => Some((x.t, x.axis.index(), magnitude)),
            _ => None,
        })
        .collect();
    steps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut d = [0.0; 3];
    let mut out = vec![d];
    for (_, axis, magnitude) in steps {
        d[axis] += magnitude;
        out.push(d);
    }
    out
}

/// The largest pitch, rad, that the flight reference's travel acceleration needs on top of
/// the travel disturbance at any set-point of `scenario` under any set of its disturbances
/// acting together: atan(J_ψ (a + |d_ψ|) / (L_a v1 cos ε)) at the trim v1, with a the limit
/// [`ReferenceDemand::travel_acc`] gives for the trim's hover thrust v1 / cos ε (eqs 1b, 2, 6).
/// π/2 (no pitch gives that travel acceleration) where a trim needs v1 ≤ 0 or is not finite,
/// which any envelope below π/2 / 0.9 refuses; `None` for the paper's unlimited reference (no
/// reference test). What the reference test of [`feasibility`] compares with
/// the envelope, and what `montecarlo --draws` reports per draw.
pub fn reference_pitch(p: &HeliParams, scenario: &Scenario, env: &Envelope) -> Option<f64> {
    let r = env.reference.as_ref()?;
    let stages = disturbance_stages(scenario);
    let mut most = f64::NEG_INFINITY;
    for step in &scenario.steps {
        for &dist in &stages {
            let t = trim(p, step.elevation, dist);
            let a = r.travel_acc(t.v1 / step.elevation.cos());
            let v2 = p.j_travel * (a + dist[2].abs()) / p.l_a;
            let pitch = (v2 / (t.v1 * step.elevation.cos())).atan();
            most = most.max(if t.v1 > 0.0 && !pitch.is_nan() {
                pitch
            } else {
                std::f64::consts::FRAC_PI_2
            });
        }
    }
    Some(most)
}

/// Classify plant `p` flying `scenario` in `envelope`: trim at every set-point of the scenario,
/// under every set of its persistent disturbances acting together at some moment
/// ([`disturbance_stages`]: they start part-way through the run), and,
/// where the helicopter starts on a table, lift-off from it within the limits. With a
/// flight reference, also the reference test: at every such trim the pitch
/// atan(J_ψ (a + |d_ψ|) / (L_a v1 cos ε)) that the reference's travel acceleration a (for the
/// trim's hover thrust v1 / cos ε, [`ReferenceDemand::travel_acc`]) on top of the disturbance
/// needs (eqs 1b, 2, 6) must stay within the pitch share of the envelope.
pub fn feasibility(p: &HeliParams, scenario: &Scenario, env: &Envelope, m: &Margins) -> Infeasible {
    let stages = disturbance_stages(scenario);
    let within = |v: f64, lo: f64, hi: f64| {
        let lo = if lo.is_finite() {
            lo * m.limit_share
        } else {
            lo
        };
        let hi = if hi.is_finite() {
            hi * m.limit_share
        } else {
            hi
        };
        v >= lo && v <= hi
    };
    let sig = env.signal_limit;
    let mut why = Infeasible::default();
    for step in &scenario.steps {
        for &dist in &stages {
            let t = trim(p, step.elevation, dist);
            why.v1 |= t.v1.is_nan() || t.v1 < m.v1_min;
            let forces_ok = within(t.rotors.0, env.thrust.0, env.thrust.1)
                && within(t.rotors.1, env.thrust.0, env.thrust.1);
            let signals_ok = [t.v1, t.v2, t.u2].iter().all(|&v| within(v, -sig, sig));
            why.limits |= !(forces_ok && signals_ok);
            why.pitch |= t.pitch.is_nan() || t.pitch.abs() > m.pitch_share * env.pitch;
        }
    }
    if let Some(pitch) = reference_pitch(p, scenario, env) {
        why.reference = pitch > m.pitch_share * env.pitch; // never NaN: see reference_pitch
    }
    if let Some(table) = env.table {
        // Level on the table the rotors must beat gravity (and a disturbance pushing down).
        let most = (2.0 * env.thrust.1).min(sig) * m.limit_share;
        for &dist in &stages {
            let need = trim(p, table, dist).v1;
            why.lift_off |= need.is_nan() || need > most;
        }
    }
    why
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nominal() -> Scenario {
        Scenario::builtin("nominal").unwrap()
    }

    fn envelope(profile: &str) -> Envelope {
        let profile = Profile::builtin(profile).unwrap();
        let g = super::super::run::gains_for_profile(&Default::default(), &profile);
        Envelope::of(&profile, &g.autopilot)
    }

    fn paper() -> Envelope {
        envelope("paper")
    }

    fn rig() -> Envelope {
        envelope("rig")
    }

    #[test]
    fn trim_holds_the_plant_still() {
        let p = HeliParams::default();
        let d = [0.3, -0.2, 0.5];
        let t = trim(&p, 0.3, d);
        let x = [0.3, t.pitch, 0.0, 0.0, 0.0, 0.0];
        let u = heli_sim::Inputs {
            front: t.rotors.0,
            back: t.rotors.1,
            accel_disturbance: d,
        };
        let dx = heli_sim::model::derivative(&p, &x, &u);
        for a in &dx[3..] {
            assert!(a.abs() < 1e-12, "{dx:?}");
        }
    }

    #[test]
    fn nominal_plant_is_feasible_under_both_profiles() {
        let p = HeliParams::default();
        let m = Margins::default();
        assert!(!feasibility(&p, &nominal(), &paper(), &m).any());
        let rig = rig();
        assert_eq!(rig.table, Some(-0.48));
        assert!(!feasibility(&p, &nominal(), &rig, &m).any());
    }

    #[test]
    fn a_plant_with_positive_gravity_torque_needs_downward_thrust_and_is_infeasible() {
        // Body heavier than the counterweight: G > 0, so hovering needs v1 < 0.
        let p = HeliParams {
            m_h: 2.2,
            ..HeliParams::default()
        };
        assert!(p.gravity_torque() > 0.0);
        let why = feasibility(&p, &nominal(), &paper(), &Margins::default());
        assert!(why.v1 && why.any(), "{why:?}");
    }

    #[test]
    fn a_rig_draw_too_heavy_to_lift_off_is_infeasible() {
        let p = HeliParams::default().scaled(2.0, 2.0);
        let why = feasibility(&p, &nominal(), &rig(), &Margins::default());
        assert!(why.lift_off, "{why:?}");
        // The same plant under `paper` (unlimited rotors, ±20 signals) is flyable.
        assert!(!feasibility(&p, &nominal(), &paper(), &Margins::default()).any());
    }

    #[test]
    fn a_travel_disturbance_needing_pitch_beyond_the_stops_is_infeasible() {
        // Holding travel against 1.6 rad/s² at ε = 0.3 needs θ = atan(2.51 N / 4.03 N) =
        // 0.56 rad, beyond 0.9 of the rig's 0.56 rad stops.
        let mut s = nominal();
        s.disturbances.push(heli_sim::Disturbance {
            t: 2.0,
            axis: heli_sim::Axis::Travel,
            kind: DisturbanceKind::Acceleration {
                magnitude: 1.6,
                duration: None,
            },
        });
        let why = feasibility(&HeliParams::default(), &s, &rig(), &Margins::default());
        assert!(why.pitch && !why.v1, "{why:?}");
    }

    #[test]
    fn a_travel_disturbance_before_the_elevation_disturbance_is_tested_on_its_own() {
        // A light plant whose travel disturbance needs a pitch it can hold only once an
        // elevation disturbance (pushing down: more thrust) has started: with the travel one
        // first, there is a moment it cannot hold; with the elevation one first, there is none.
        // Hover thrust 0.64 N: the travel disturbance alone needs atan(2.15) = 1.14 rad at
        // ε = 0.3, beyond 0.9 · 1.2; with the elevation disturbance's 1.57 N more, 0.54 rad.
        let light = HeliParams {
            m_w: 1.87 * 0.795,
            ..HeliParams::default()
        };
        let with = |travel_at: f64, elevation_at: f64| {
            let mut s = nominal();
            for (t, axis, magnitude) in [
                (travel_at, heli_sim::Axis::Travel, 0.8),
                (elevation_at, heli_sim::Axis::Elevation, -1.0),
            ] {
                s.disturbances.push(heli_sim::Disturbance {
                    t,
                    axis,
                    kind: DisturbanceKind::Acceleration {
                        magnitude,
                        duration: None,
                    },
                });
            }
            s
        };
        let m = Margins::default();
        let travel_first = feasibility(&light, &with(1.0, 3.0), &paper(), &m);
        assert!(travel_first.pitch, "{travel_first:?}");
        let elevation_first = feasibility(&light, &with(3.0, 1.0), &paper(), &m);
        assert!(!elevation_first.any(), "{elevation_first:?}");
        assert_eq!(disturbance_stages(&with(1.0, 3.0)).len(), 3);
        assert_eq!(disturbance_stages(&with(3.0, 1.0))[1], [-1.0, 0.0, 0.0]);
    }

    #[test]
    fn a_light_plant_that_cannot_follow_the_flight_reference_fails_only_the_reference_test() {
        // Paper profile, a flight reference of ψ̈ ≤ 3.1 rad/s²: the nominal plant needs
        // atan(1.568 · 3.1 / (4.41 · cos 0.3)) = 0.86 rad ≤ 0.9 · 1.2; a counterweight 15 %
        // lighter leaves G = −1.10 N·m, 1.67 N of hover thrust, and needs 1.25 rad.
        let limits = FlightLimits {
            travel_acc: 3.1,
            ..FlightLimits::default()
        };
        let demand = ReferenceDemand {
            limits,
            autopilot: AutopilotConfig::default(),
            adaptive: false,
        };
        let env = Envelope {
            reference: Some(demand),
            ..paper()
        };
        let m = Margins::default();
        assert!(!feasibility(&HeliParams::default(), &nominal(), &env, &m).any());
        let light = HeliParams {
            m_w: 1.87 * 0.85,
            ..HeliParams::default()
        };
        let why = feasibility(&light, &nominal(), &env, &m);
        assert!(why.reference && !why.at_trim() && why.any(), "{why:?}");
        // The pitch the test compared, as `montecarlo --draws` reports it (the largest over
        // the set-points: 0.88 rad for the nominal plant).
        let nominal_pitch = reference_pitch(&HeliParams::default(), &nominal(), &env);
        assert!(
            nominal_pitch.is_some_and(|p| (0.85..0.9).contains(&p)),
            "{nominal_pitch:?}"
        );
        let light_pitch = reference_pitch(&light, &nominal(), &env);
        assert!(
            light_pitch.is_some_and(|p| p > 0.9 * 1.2),
            "{light_pitch:?}"
        );
        // Without a reference limit (the paper's reference) there is no such test.
        assert!(!feasibility(&light, &nominal(), &paper(), &m).any());
        assert_eq!(reference_pitch(&light, &nominal(), &paper()), None);
        // A reference scaled for the plant's hover thrust asks it for 1.67/4.41 of 3.1 rad/s²:
        // 0.86 rad again.
        let adaptive = Envelope {
            reference: Some(ReferenceDemand {
                adaptive: true,
                ..demand
            }),
            ..paper()
        };
        assert!(!feasibility(&light, &nominal(), &adaptive, &m).any());
    }
}
