//! One closed-loop run: a scenario flown by a controller on the simulated plant under a
//! profile, producing the paper's metrics and, on request, the time series of its figures.
//! Deterministic: the same spec and seed give bit-identical results.

use super::metrics::{
    Metrics, MetricsAccumulator, MetricsConfig, TickSignals, acceleration_disturbance,
    reference_pitch,
};
use crate::control::reference::SetpointStep;
use crate::control::registry::Gains;
use crate::pilot::Pilot;
use crate::plant::{Plant, SimPlant};
use heli_sim::{HeliParams, Profile, Scenario};
use serde::Serialize;

/// Everything that defines a run.
#[derive(Debug, Clone)]
pub struct RunSpec<'a> {
    /// The test (plant changes, disturbances, set-point steps, duration).
    pub scenario: &'a Scenario,
    /// Sensor, rotor and stop realism.
    pub profile: &'a Profile,
    /// Controller name (see `control::registry::CONTROLLERS`).
    pub controller: &'a str,
    /// Gains of every controller.
    pub gains: &'a Gains,
    /// The nominal helicopter the scenario modifies.
    pub nominal: HeliParams,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Control rate, Hz (Table 2: 100).
    pub rate_hz: f64,
    /// Keep the per-tick time series.
    pub record: bool,
}

impl<'a> RunSpec<'a> {
    /// A 100 Hz run of the Table 1 helicopter with seed 0 and no recording.
    pub fn new(
        scenario: &'a Scenario,
        profile: &'a Profile,
        controller: &'a str,
        gains: &'a Gains,
    ) -> Self {
        Self {
            scenario,
            profile,
            controller,
            gains,
            nominal: HeliParams::default(),
            seed: 0,
            rate_hz: 100.0,
            record: false,
        }
    }
}

/// One control tick of a recorded run (what Figures 4–8 plot).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// True ε, θ, ψ, rad.
    pub angles: [f64; 3],
    /// References ε*, θ_ref (the common pitch reference, `metrics::reference_pitch`), ψ*, rad.
    pub references: [f64; 3],
    /// Tracking errors of ε, θ, ψ (true angle − reference), rad.
    pub errors: [f64; 3],
    /// v1, v2, u2, N.
    pub controls: [f64; 3],
    /// Rotor forces produced F_f, F_b, N.
    pub rotors: [f64; 2],
    /// Adapted weights of the controller (ε, ψ, θ), empty when it adapts none.
    pub weights: Vec<f64>,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The figures.
    pub metrics: Metrics,
    /// The time series, when recorded.
    pub samples: Vec<Sample>,
}

/// The autopilot limits a vehicle flying this profile would be configured with: the
/// profile's control-signal saturation and rotor limits, and a pitch command kept 10 % inside
/// the pitch stops where there are stops.
pub fn gains_for_profile(gains: &Gains, profile: &Profile) -> Gains {
    let mut g = gains.clone();
    g.autopilot.signal_limit = profile.control_limit;
    g.autopilot.rotor_min = profile.rotors.thrust_min;
    g.autopilot.rotor_max = profile.rotors.thrust_max;
    if let Some(stops) = &profile.stops {
        let stop = (-stops.pitch_min).min(stops.pitch_max);
        g.autopilot.pitch_limit = g.autopilot.pitch_limit.min(0.9 * stop);
    }
    g
}

/// Fly the spec. Errors only for specs that cannot start (bad profile, unknown controller).
pub fn run(spec: &RunSpec<'_>) -> anyhow::Result<RunResult> {
    let dt = 1.0 / spec.rate_hz;
    let mut plant = SimPlant::for_scenario(spec.profile, spec.scenario, &spec.nominal, spec.seed)?;
    let first = plant.measure();
    let schedule = spec
        .scenario
        .steps
        .iter()
        .map(|s| SetpointStep {
            t: s.t,
            elevation: s.elevation,
            travel: s.travel,
        })
        .collect();
    let gains = gains_for_profile(spec.gains, spec.profile);
    let mut pilot = Pilot::new(spec.controller, gains, &first)?.with_schedule(schedule);
    let ticks = (spec.scenario.duration * spec.rate_hz).round() as usize;
    let mut acc = MetricsAccumulator::new(MetricsConfig::default(), spec.scenario.duration);
    let mut samples = Vec::with_capacity(if spec.record { ticks } else { 0 });
    let mut m = first;
    let params = *plant.simulator().params();
    for _ in 0..ticks {
        let out = pilot.tick(&m, dt);
        let truth = *plant.simulator().state();
        let reference = pilot.reference();
        // e_θ against the one pitch the reference needs on this plant, not this
        // controller's own θ* (docs/control.md §7).
        let pitch_ref = reference_pitch(
            &params,
            &reference.elevation,
            &reference.travel,
            acceleration_disturbance(spec.scenario, m.t),
        );
        let refs = [reference.elevation.pos, pitch_ref, reference.travel.pos];
        let errors = [truth[0] - refs[0], truth[1] - refs[1], truth[2] - refs[2]];
        let rotors = plant.simulator().rotor_forces();
        let signals = TickSignals {
            t: m.t,
            errors,
            controls: [out.v1, out.v2, out.u2],
            rotors,
            pitch: truth[1],
            fault: out.fault.is_some(),
        };
        acc.add(&signals, dt);
        if spec.record {
            samples.push(Sample {
                t: m.t,
                angles: [truth[0], truth[1], truth[2]],
                references: refs,
                errors,
                controls: signals.controls,
                rotors: [rotors.0, rotors.1],
                weights: pilot.weights(),
            });
        }
        plant.step(out.front, out.back, dt);
        m = plant.measure();
    }
    Ok(RunResult {
        metrics: acc.finish(),
        samples,
    })
}
