//! The paper's performance indices (eq. 31) and the extra figures the evaluation reports,
//! accumulated sample by sample, and the one pitch reference every controller's e_θ is
//! measured against.
//!
//! One accumulator for every closed loop: `evaluate`'s tables and the vehicle's telemetry
//! (NAMED_VALUE ZETA_E/ZETA_C, through [`crate::onboard`]) both add [`TickSignals::of`] to a
//! [`MetricsAccumulator`]. The errors are e = x − (ε*, θ_ref, ψ*) with the common θ_ref of
//! [`reference_pitch`] (docs/control.md §7) in both; what x and the plant behind θ_ref are is
//! the [`ErrorBasis`]: the evaluation takes the simulator's true angles, the run's true plant
//! and the disturbances acting; the vehicle, which knows neither, its measured angles and
//! the nominal model of Table 1 with no disturbance.

use crate::control::{Output, RefPoint, Reference};
use heli_sim::{DisturbanceKind, HeliParams, Scenario};
use serde::{Deserialize, Serialize};

/// The pitch the reference trajectory needs on the true plant `p`: eqs (1a), (1b) solved for
/// the virtual inputs of eq. (2) at the reference's angles and accelerations, then eq. (6).
///
/// J_ε ε̈* = G cos ε* + L_a v1 + J_ε d_ε and J_ψ ψ̈* = L_a v2 + J_ψ d_ψ give
/// v1 = (J_ε (ε̈* − d_ε) − G cos ε*) / L_a and v2 = J_ψ (ψ̈* − d_ψ) / L_a; then
/// θ_ref = atan(v2 / (v1 cos ε*)), which is eq. (6) with the sign S = sgn v1 of eq. (5) (the
/// pitch that realises v1 and v2 with u1 of either sign), in [−π/2, π/2]. `accel_disturbance`
/// (d_ε, d_θ, d_ψ, rad/s²) is what acts on the plant now ([`acceleration_disturbance`]): the
/// pitch needed to hold the reference against it. It is the same for every controller, unlike
/// each autopilot's own filtered and limited θ*, so ζ_e's pitch part is comparable. It is not
/// limited to the pitch envelope: a reference that asks for more shows as pitch error for all.
pub fn reference_pitch(
    p: &HeliParams,
    elevation: &RefPoint,
    travel: &RefPoint,
    accel_disturbance: [f64; 3],
) -> f64 {
    let cos_eps = elevation.pos.cos();
    let v1 = (p.j_elevation * (elevation.acc - accel_disturbance[0])
        - p.gravity_torque() * cos_eps)
        / p.l_a;
    let v2 = p.j_travel * (travel.acc - accel_disturbance[2]) / p.l_a;
    let den = v1 * cos_eps;
    if den.abs() > 0.0 {
        (v2 / den).atan()
    } else if v2.abs() > 0.0 {
        std::f64::consts::FRAC_PI_2.copysign(v2)
    } else {
        0.0
    }
}

/// The scenario's acceleration disturbances acting at time `t` on ε, θ, ψ, rad/s² (as the
/// simulator applies them, with its 1 ns tolerance on the start and end times).
pub fn acceleration_disturbance(scenario: &Scenario, t: f64) -> [f64; 3] {
    const TIME_EPS: f64 = 1e-9;
    let mut acc = [0.0; 3];
    for d in &scenario.disturbances {
        if let DisturbanceKind::Acceleration {
            magnitude,
            duration,
        } = d.kind
        {
            let started = t >= d.t - TIME_EPS;
            let running = duration.is_none_or(|len| t < d.t + len - TIME_EPS);
            if started && running {
                acc[d.axis.index()] += magnitude;
            }
        }
    }
    acc
}

/// Settings of the derived figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MetricsConfig {
    /// Band a tracking error must stay inside to count as settled, rad.
    pub settle_band: f64,
    /// An axis error larger than this in the last second of a run makes it unstable, rad:
    /// a run that stays bounded but keeps an offset is stable, not converged.
    pub stable_band: f64,
    /// Every axis error within this over the last second makes a run converged, rad.
    pub converged_band: f64,
    /// A pitch beyond this at any time makes a run unstable, rad.
    pub pitch_bound: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            settle_band: 0.01,
            stable_band: 0.5,
            converged_band: 0.01,
            pitch_bound: 1.4,
        }
    }
}

/// The figures of one closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// ζ_e = ∫ (e_ε² + e_ψ² + e_θ²) dt, rad²·s (eq. 31a).
    pub zeta_e: f64,
    /// ζ_c = ∫ (v1² + v2² + u2²) dt, N²·s (eq. 31b).
    pub zeta_c: f64,
    /// Time after which |e_ε| and |e_ψ| stay within the settle band to the end, s.
    pub settling_time: Option<f64>,
    /// Largest |e_ε| or |e_ψ| over the run, rad.
    pub max_error: f64,
    /// Largest |F_f| or |F_b| actually produced, N.
    pub peak_rotor: f64,
    /// |e| of ε, θ, ψ at the end, rad.
    pub final_error: [f64; 3],
    /// Largest |e| of ε, θ, ψ over the last second, rad.
    pub last_second_error: [f64; 3],
    /// Ticks on which the controller reported a fault and the safe output was used.
    pub faults: u32,
    /// Finite throughout, pitch within bounds, errors of the last second within the stable
    /// band, no fault.
    pub stable: bool,
    /// Stable, and every error of the last second within the converged band.
    pub converged: bool,
    /// The pitch went beyond the pitch bound at some moment (then the run is not `stable`,
    /// even if it recovered).
    #[serde(default)]
    pub pitch_exceeded: bool,
    /// Finite throughout, no fault, and every error of the last second within the stable band:
    /// `stable` without the pitch bound.
    #[serde(default)]
    pub bounded_end: bool,
}

/// What became of a flown run, from its [`Metrics`] (the Monte Carlo classes; an infeasible
/// draw is classified before flying and never gets one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Stable and every error of the last second within the converged band.
    Converged,
    /// Stable, an offset beyond the converged band left.
    Offset,
    /// The pitch left its bound for a while, but the run ended finite, fault-free and with
    /// every error of the last second within the stable band.
    EnvelopeRecovered,
    /// Non-finite, a fault, or an error of the last second beyond the stable band.
    Diverged,
}

impl Outcome {
    /// The class of a run's metrics.
    pub fn of(m: &Metrics) -> Self {
        if m.converged {
            Outcome::Converged
        } else if m.stable {
            Outcome::Offset
        } else if m.pitch_exceeded && m.bounded_end {
            Outcome::EnvelopeRecovered
        } else {
            Outcome::Diverged
        }
    }
}

/// Accumulates [`Metrics`] over a run (trapezoid-free rectangle rule at the control rate,
/// the discrete form of eq. 31 at the sampling period).
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    cfg: MetricsConfig,
    duration: f64,
    zeta_e: f64,
    zeta_c: f64,
    last_unsettled: f64,
    max_error: f64,
    peak_rotor: f64,
    final_error: [f64; 3],
    last_second: [f64; 3],
    faults: u32,
    finite: bool,
    pitch_ok: bool,
}

/// What a tick's errors are taken on (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorBasis<'a> {
    /// ε, θ, ψ, rad: the true angles (evaluation) or the measured ones (vehicle).
    pub angles: [f64; 3],
    /// The plant θ_ref is computed on.
    pub params: &'a HeliParams,
    /// Acceleration disturbances acting (d_ε, d_θ, d_ψ), rad/s².
    pub accel_disturbance: [f64; 3],
    /// Rotor forces produced, N; `None`: the ones commanded this tick.
    pub rotors: Option<(f64, f64)>,
}

impl<'a> ErrorBasis<'a> {
    /// The vehicle's basis: measured `angles`, θ_ref on `model` with no disturbance known,
    /// the commanded rotor forces.
    pub fn measured(angles: [f64; 3], model: &'a HeliParams) -> Self {
        Self {
            angles,
            params: model,
            accel_disturbance: [0.0; 3],
            rotors: None,
        }
    }
}

/// One tick's signals, as the accumulator needs them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickSignals {
    /// Time at the start of the tick, s.
    pub t: f64,
    /// References the errors are taken against: ε*, θ_ref, ψ*, rad.
    pub references: [f64; 3],
    /// Tracking errors of ε, θ, ψ, rad.
    pub errors: [f64; 3],
    /// v1, v2, u2, N.
    pub controls: [f64; 3],
    /// Rotor forces produced, N.
    pub rotors: (f64, f64),
    /// True pitch, rad.
    pub pitch: f64,
    /// The controller reported a fault.
    pub fault: bool,
}

impl TickSignals {
    /// The signals of a pilot period at time `t` that gave `out` with the reference
    /// `reference` in force: e = x − (ε*, θ_ref, ψ*) on `basis` (eq. 31's integrands).
    pub fn of(t: f64, reference: &Reference, out: &Output, basis: &ErrorBasis<'_>) -> Self {
        let pitch_ref = reference_pitch(
            basis.params,
            &reference.elevation,
            &reference.travel,
            basis.accel_disturbance,
        );
        let references = [reference.elevation.pos, pitch_ref, reference.travel.pos];
        let a = basis.angles;
        Self {
            t,
            references,
            errors: [
                a[0] - references[0],
                a[1] - references[1],
                a[2] - references[2],
            ],
            controls: [out.v1, out.v2, out.u2],
            rotors: basis.rotors.unwrap_or((out.front, out.back)),
            pitch: a[1],
            fault: out.fault.is_some(),
        }
    }
}

impl MetricsAccumulator {
    /// Start accumulating for a run of `duration` seconds.
    pub fn new(cfg: MetricsConfig, duration: f64) -> Self {
        Self {
            cfg,
            duration,
            zeta_e: 0.0,
            zeta_c: 0.0,
            last_unsettled: 0.0,
            max_error: 0.0,
            peak_rotor: 0.0,
            final_error: [0.0; 3],
            last_second: [0.0; 3],
            faults: 0,
            finite: true,
            pitch_ok: true,
        }
    }

    /// Add one control period of length `dt`.
    pub fn add(&mut self, s: &TickSignals, dt: f64) {
        let e = s.errors;
        let c = s.controls;
        let extra = [s.rotors.0, s.rotors.1, s.pitch];
        if !e.iter().chain(&c).chain(&extra).all(|v| v.is_finite()) {
            self.finite = false;
            return;
        }
        self.zeta_e += (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) * dt;
        self.zeta_c += (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) * dt;
        let axis_err = e[0].abs().max(e[2].abs());
        self.max_error = self.max_error.max(axis_err);
        if axis_err > self.cfg.settle_band {
            self.last_unsettled = s.t + dt;
        }
        self.peak_rotor = self.peak_rotor.max(s.rotors.0.abs()).max(s.rotors.1.abs());
        self.final_error = e.map(f64::abs);
        if s.t >= self.duration - 1.0 {
            for (worst, err) in self.last_second.iter_mut().zip(e) {
                *worst = worst.max(err.abs());
            }
        }
        self.faults += u32::from(s.fault);
        self.pitch_ok &= s.pitch.abs() <= self.cfg.pitch_bound;
    }

    /// Running ζ_e and ζ_c over the ticks added so far whose signals were all finite (what
    /// telemetry shows: one bad tick does not blank it; [`Self::finish`] reports NaN then).
    pub fn zeta(&self) -> (f64, f64) {
        (self.zeta_e, self.zeta_c)
    }

    /// The figures of the run so far.
    pub fn finish(&self) -> Metrics {
        let band = self.cfg.stable_band;
        let settled = self.last_unsettled < self.duration - 1e-9;
        let bounded_end =
            self.finite && self.faults == 0 && self.last_second.iter().all(|&e| e <= band);
        let stable = bounded_end && self.pitch_ok;
        let nan_if_unstable = |v: f64| if self.finite { v } else { f64::NAN };
        Metrics {
            zeta_e: nan_if_unstable(self.zeta_e),
            zeta_c: nan_if_unstable(self.zeta_c),
            settling_time: (settled && self.finite).then_some(self.last_unsettled),
            max_error: self.max_error,
            peak_rotor: self.peak_rotor,
            final_error: self.final_error,
            last_second_error: self.last_second,
            faults: self.faults,
            stable,
            converged: stable
                && self
                    .last_second
                    .iter()
                    .all(|&e| e <= self.cfg.converged_band),
            pitch_exceeded: !self.pitch_ok,
            bounded_end,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(pos: f64, acc: f64) -> RefPoint {
        RefPoint { pos, vel: 0.0, acc }
    }

    #[test]
    fn reference_pitch_is_zero_at_rest_and_inverts_the_model() {
        let p = HeliParams::default();
        assert!(reference_pitch(&p, &at(0.3, 0.0), &at(1.0, 0.0), [0.0; 3]).abs() < 1e-15);
        // Fly the model forward at a known pitch and thrust, read the accelerations it gives,
        // and ask for the pitch back (with disturbances on every axis).
        let d = [0.4, -0.7, 0.9];
        for (eps, theta, u1) in [(0.3, 0.4, 6.0), (-0.2, -0.9, 5.0), (0.1, 0.0, 4.5)] {
            let x = [eps, theta, 0.0, 0.0, 0.0, 0.0];
            let u = heli_sim::Inputs {
                front: u1 / 2.0,
                back: u1 / 2.0,
                accel_disturbance: d,
            };
            let dx = heli_sim::model::derivative(&p, &x, &u);
            let got = reference_pitch(&p, &at(eps, dx[3]), &at(0.0, dx[5]), d);
            assert!((got - theta).abs() < 1e-12, "{got} vs {theta}");
        }
    }

    #[test]
    fn reference_pitch_with_net_downward_thrust_has_the_sign_of_eq_5() {
        // G > 0 (heavier body side): hovering needs v1 < 0. Pushing travel forward (ψ̈* > 0)
        // then needs v2 > 0 with u1 < 0, i.e. a negative pitch: eq. 6 with S = sgn v1.
        let p = HeliParams {
            m_h: 2.5,
            ..HeliParams::default()
        };
        assert!(p.gravity_torque() > 0.0);
        let th = reference_pitch(&p, &at(0.0, 0.0), &at(0.0, 1.0), [0.0; 3]);
        assert!(th < 0.0 && th > -std::f64::consts::FRAC_PI_2, "{th}");
        assert!(reference_pitch(&p, &at(0.0, 0.0), &at(0.0, 0.0), [0.0; 3]).abs() < 1e-15);
    }

    #[test]
    fn acceleration_disturbances_are_summed_while_active() {
        let mut s = Scenario::builtin("disturbance").unwrap();
        s.disturbances = vec![
            heli_sim::Disturbance {
                t: 2.0,
                axis: heli_sim::Axis::Travel,
                kind: DisturbanceKind::Acceleration {
                    magnitude: 1.0,
                    duration: Some(1.0),
                },
            },
            heli_sim::Disturbance {
                t: 2.5,
                axis: heli_sim::Axis::Travel,
                kind: DisturbanceKind::Acceleration {
                    magnitude: 0.5,
                    duration: None,
                },
            },
        ];
        assert_eq!(acceleration_disturbance(&s, 1.99), [0.0; 3]);
        assert_eq!(acceleration_disturbance(&s, 2.0), [0.0, 0.0, 1.0]);
        assert_eq!(acceleration_disturbance(&s, 2.7), [0.0, 0.0, 1.5]);
        assert_eq!(acceleration_disturbance(&s, 3.5), [0.0, 0.0, 0.5]);
    }

    #[test]
    fn integrals_follow_eq_31() {
        let mut m = MetricsAccumulator::new(MetricsConfig::default(), 1.0);
        for i in 0..100 {
            let s = TickSignals {
                t: i as f64 * 0.01,
                errors: [0.1, 0.2, 0.0],
                controls: [3.0, 4.0, 0.0],
                ..Default::default()
            };
            m.add(&s, 0.01);
        }
        let r = m.finish();
        assert!((r.zeta_e - 0.05).abs() < 1e-12);
        assert!((r.zeta_c - 25.0).abs() < 1e-9);
        assert!(
            r.stable && !r.converged,
            "0.2 rad of pitch error is bounded, not converged"
        );
        assert_eq!(r.settling_time, None);
    }

    /// Ten 0.01 s ticks of a 1 s run with these errors and pitch.
    fn flown(errors: [f64; 3], pitch: f64) -> Metrics {
        let mut m = MetricsAccumulator::new(MetricsConfig::default(), 0.1);
        for i in 0..10 {
            let s = TickSignals {
                t: i as f64 * 0.01,
                errors,
                pitch: if i == 3 { pitch } else { 0.0 },
                ..Default::default()
            };
            m.add(&s, 0.01);
        }
        m.finish()
    }

    #[test]
    fn outcome_classes_separate_offset_recovery_and_divergence() {
        assert_eq!(Outcome::of(&flown([0.001; 3], 0.0)), Outcome::Converged);
        assert_eq!(Outcome::of(&flown([0.2, 0.0, 0.0], 0.0)), Outcome::Offset);
        let excursion = flown([0.001; 3], 1.5);
        assert!(!excursion.stable && excursion.pitch_exceeded);
        assert_eq!(Outcome::of(&excursion), Outcome::EnvelopeRecovered);
        assert_eq!(
            Outcome::of(&flown([0.001, 0.0, 0.9], 0.0)),
            Outcome::Diverged
        );
        assert_eq!(
            Outcome::of(&flown([0.001, 0.0, 0.9], 1.5)),
            Outcome::Diverged
        );
        assert_eq!(
            Outcome::of(&flown([f64::NAN, 0.0, 0.0], 0.0)),
            Outcome::Diverged
        );
    }

    #[test]
    fn settling_and_non_finite_runs() {
        let mut m = MetricsAccumulator::new(MetricsConfig::default(), 2.0);
        for i in 0..200 {
            let t = i as f64 * 0.01;
            let e = if t < 0.5 { 0.1 } else { 0.001 };
            m.add(
                &TickSignals {
                    t,
                    errors: [e, 0.0, e],
                    ..Default::default()
                },
                0.01,
            );
        }
        let r = m.finish();
        assert!((r.settling_time.unwrap() - 0.5).abs() < 1e-9);
        assert!(r.stable && r.converged);
        m.add(
            &TickSignals {
                t: 2.0,
                errors: [f64::NAN, 0.0, 0.0],
                ..Default::default()
            },
            0.01,
        );
        assert!(!m.finish().stable);
        assert!(m.finish().zeta_e.is_nan());
    }
}
