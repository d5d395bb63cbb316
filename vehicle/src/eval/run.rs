//! One closed-loop run: a scenario flown by a controller on the simulated plant under a
//! profile, producing the paper's metrics and, on request, the time series of its figures.
//! Deterministic: the same spec and seed give bit-identical results.
//!
//! No MAVLink here: the run flies the vehicle core's pilot path ([`fly_period`], what
//! [`crate::onboard::VehicleCore`] runs each armed tick) with the scenario's set-point
//! schedule in place of the ground station, and the same metrics accumulator as telemetry.

use super::metrics::{
    ErrorBasis, Metrics, MetricsAccumulator, MetricsConfig, acceleration_disturbance,
};
use crate::control::reference::{FlightLimits, SetpointStep};
use crate::control::registry::{ControllerKind, Gains};
use crate::onboard::fly_period;
use crate::pilot::Pilot;
use crate::plant::{Plant, PlantMeasurement, SimPlant};
use heli_sim::{HeliParams, LaneTally, Profile, Scenario, Simulator, step_lanes};
use serde::Serialize;
use std::collections::VecDeque;

/// Everything that defines a run.
#[derive(Debug, Clone)]
pub struct RunSpec<'a> {
    /// The test (plant changes, disturbances, set-point steps, duration).
    pub scenario: &'a Scenario,
    /// Sensor, rotor and stop realism.
    pub profile: &'a Profile,
    /// The controller flown.
    pub controller: ControllerKind,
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
    /// Factor on the rotor forces the plant receives (1: none): a loss or excess of loop
    /// gain, for the tuner's margin tests.
    pub loop_gain: f64,
    /// Control periods by which the rotor commands reach the plant late (0: none), for the
    /// tuner's delay-margin test.
    pub extra_delay: usize,
}

impl<'a> RunSpec<'a> {
    /// A 100 Hz run of the Table 1 helicopter with seed 0 and no recording.
    pub fn new(
        scenario: &'a Scenario,
        profile: &'a Profile,
        controller: ControllerKind,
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
            loop_gain: 1.0,
            extra_delay: 0,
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
    /// Adapted weights of the controller (ε, θ, ψ), empty when it adapts none.
    pub weights: Vec<f64>,
}

/// Figures of a run the tuner's penalties need beyond [`Metrics`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunExtras {
    /// Largest |θ| over the run, rad.
    pub max_pitch: f64,
    /// The autopilot's pitch-command limit in force (the envelope), rad.
    pub pitch_envelope: f64,
    /// Share of the control periods on which some limit was active on a law's output
    /// (saturation, pitch-command limit, rotor limits), 0…1.
    pub saturated: f64,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The figures.
    pub metrics: Metrics,
    /// The time series, when recorded.
    pub samples: Vec<Sample>,
    /// How many of each sample's weights belong to ε, θ, ψ (the controller's own counts).
    pub weight_axes: [usize; 3],
}

/// The gains with the limits a vehicle flying this profile is configured with. This is the
/// one place where the plant's physics meet the gains: the rotor limits are the profile's;
/// the control-signal saturation is the gains' ceiling (the paper's ±20) capped at what both
/// rotors give together (2 × 2.85 N = 5.7 N on the rig); the pitch command is kept 10 %
/// inside the pitch stops where there are stops; and, when the gains fly the flight
/// reference, its acceleration and jerk limits are derived from Table 1's model and those
/// autopilot limits ([`FlightLimits::derive`]). Gains flying the paper's reference (no
/// limits) keep it.
pub fn gains_for_profile(gains: &Gains, profile: &Profile) -> Gains {
    let mut g = gains.clone();
    let rotors = &profile.rotors;
    let both_rotors = 2.0 * rotors.thrust_max.max(-rotors.thrust_min);
    g.autopilot.signal_limit = g.autopilot.signal_limit.min(both_rotors);
    g.autopilot.rotor_min = profile.rotors.thrust_min;
    g.autopilot.rotor_max = profile.rotors.thrust_max;
    if let Some(stops) = &profile.stops {
        let stop = (-stops.pitch_min).min(stops.pitch_max);
        g.autopilot.pitch_limit = g.autopilot.pitch_limit.min(0.9 * stop);
        g.reference.hover.rests_on_table = profile.initial[0] <= stops.elevation_min + 1e-9;
    }
    if g.reference.limits.is_some() {
        g.reference.limits = Some(FlightLimits::derive(
            &HeliParams::default(),
            &g.autopilot,
            profile.rotors.lag_tau,
        ));
    }
    g
}

/// Which reference a run flies: the paper's (ω_n = 5, unlimited: the reproduction) or the
/// flight reference (acceleration and jerk limited to what the profile allows).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceKind {
    /// The paper's critically damped filter, unlimited.
    Paper,
    /// The limited flight reference the vehicle flies.
    Flight,
}

impl ReferenceKind {
    /// Both, paper first.
    pub const BOTH: [Self; 2] = [Self::Paper, Self::Flight];

    /// `gains` set to fly this reference (the flight limits are derived per profile by
    /// [`gains_for_profile`]).
    pub fn apply(self, gains: &Gains) -> Gains {
        let mut g = gains.clone();
        g.reference.limits = match self {
            Self::Paper => None,
            Self::Flight => Some(g.reference.limits.unwrap_or_default()),
        };
        g
    }

    /// The name of a profile flown with this reference in tables: the profile's own name for
    /// the paper's reference (Table 3 compares against it), `<profile>+flight` otherwise.
    pub fn label(self, profile: &str) -> String {
        match self {
            Self::Paper => profile.to_string(),
            Self::Flight => format!("{profile}+flight"),
        }
    }

    /// Parse `paper` or `flight`.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::Paper),
            "flight" => Some(Self::Flight),
            _ => None,
        }
    }
}

/// The gains a vehicle flying `profile` starts from, and what `heli-vehicle params` shows:
/// the profile's checked-in tuned gains (the defaults for a profile without any) with the
/// autopilot limits the profile implies (control saturation, rotor limits, pitch command
/// inside the stops, flight-reference limits), exactly as the evaluation flies them.
pub fn profile_gains(profile: &Profile) -> Gains {
    let tuned = Gains::tuned(&profile.name).unwrap_or_default();
    gains_for_profile(&tuned, profile)
}

/// A scenario's set-point steps as the reference generator's schedule.
pub fn schedule(scenario: &Scenario) -> Vec<SetpointStep> {
    scenario
        .steps
        .iter()
        .map(|s| SetpointStep {
            t: s.t,
            elevation: s.elevation,
            travel: s.travel,
        })
        .collect()
}

/// Fly the spec. Errors only for specs that cannot start (bad profile, unknown controller).
pub fn run(spec: &RunSpec<'_>) -> anyhow::Result<RunResult> {
    run_with_extras(spec).map(|(r, _)| r)
}

/// [`run`], also returning the figures the tuner's penalties need.
pub fn run_with_extras(spec: &RunSpec<'_>) -> anyhow::Result<(RunResult, RunExtras)> {
    run_lanes(std::slice::from_ref(spec))?
        .0
        .pop()
        .ok_or_else(|| anyhow::anyhow!("a run of one spec returned nothing"))
}

/// Several runs flown in lock-step, their plants stepped four to a vector
/// ([`heli_sim::step_lanes`]): for each spec, in order, exactly what [`run_with_extras`]
/// returns for it alone (the same numbers bit for bit), and how the plants' sub-steps were
/// taken. Specs that differ in control rate or in number of periods are flown one after the
/// other.
pub fn run_lanes(
    specs: &[RunSpec<'_>],
) -> anyhow::Result<(Vec<(RunResult, RunExtras)>, LaneTally)> {
    let Some(first) = specs.first() else {
        return Ok((Vec::new(), LaneTally::default()));
    };
    let ticks = |s: &RunSpec<'_>| (s.scenario.duration * s.rate_hz).round() as usize;
    let same = |s: &RunSpec<'_>| {
        s.rate_hz.to_bits() == first.rate_hz.to_bits() && ticks(s) == ticks(first)
    };
    if !specs.iter().all(same) {
        let mut tally = LaneTally::default();
        let mut out = Vec::with_capacity(specs.len());
        for spec in specs {
            let (mut one, t) = run_lanes(std::slice::from_ref(spec))?;
            out.append(&mut one);
            tally += t;
        }
        return Ok((out, tally));
    }
    let dt = 1.0 / first.rate_hz;
    let (mut flights, mut sims): (Vec<Flight<'_>>, Vec<Simulator>) = specs
        .iter()
        .map(Flight::new)
        .collect::<anyhow::Result<Vec<_>>>()?
        .into_iter()
        .unzip();
    let mut commands = Vec::with_capacity(specs.len());
    let mut tally = LaneTally::default();
    for _ in 0..ticks(first) {
        commands.clear();
        commands.extend(
            flights
                .iter_mut()
                .zip(&sims)
                .map(|(f, sim)| f.command(sim, dt)),
        );
        tally += step_lanes(&mut sims, &commands, dt);
        for (f, sim) in flights.iter_mut().zip(&mut sims) {
            f.m = sim.measure().into();
        }
    }
    let flown = flights
        .into_iter()
        .map(|f| f.finish(ticks(first)))
        .collect();
    Ok((flown, tally))
}

/// One run in progress: everything of [`run_lanes`]'s loop but the plant.
struct Flight<'a> {
    spec: &'a RunSpec<'a>,
    pilot: Pilot,
    acc: MetricsAccumulator,
    samples: Vec<Sample>,
    /// The latest measurement.
    m: PlantMeasurement,
    /// The plant's parameters (for the common pitch reference).
    params: HeliParams,
    extras: RunExtras,
    saturated_ticks: usize,
    /// Commands on their way to the plant (the delay-margin test).
    late: VecDeque<(f64, f64)>,
}

impl<'a> Flight<'a> {
    /// The run's start and its plant.
    fn new(spec: &'a RunSpec<'a>) -> anyhow::Result<(Self, Simulator)> {
        let mut plant =
            SimPlant::for_scenario(spec.profile, spec.scenario, &spec.nominal, spec.seed)?;
        let first = plant.measure();
        let gains = gains_for_profile(spec.gains, spec.profile);
        let pitch_envelope = gains.autopilot.pitch_limit;
        let pilot =
            Pilot::new(spec.controller, gains, &first)?.with_schedule(schedule(spec.scenario));
        let ticks = (spec.scenario.duration * spec.rate_hz).round() as usize;
        let sim = plant.into_simulator();
        let flight = Self {
            spec,
            pilot,
            acc: MetricsAccumulator::new(MetricsConfig::default(), spec.scenario.duration),
            samples: Vec::with_capacity(if spec.record { ticks } else { 0 }),
            m: first,
            params: *sim.params(),
            extras: RunExtras {
                pitch_envelope,
                ..Default::default()
            },
            saturated_ticks: 0,
            late: VecDeque::with_capacity(spec.extra_delay + 1),
        };
        Ok((flight, sim))
    }

    /// One control period on the latest measurement: the rotor commands that reach the
    /// plant now (after the spec's loop gain and delay).
    fn command(&mut self, sim: &Simulator, dt: f64) -> (f64, f64) {
        let spec = self.spec;
        let truth = *sim.state();
        // e_θ against the one pitch the reference needs on this plant, not this
        // controller's own θ* (docs/control.md §7); the true angles, not the measured ones.
        let basis = ErrorBasis {
            angles: [truth[0], truth[1], truth[2]],
            params: &self.params,
            accel_disturbance: acceleration_disturbance(spec.scenario, self.m.t),
            rotors: Some(sim.rotor_forces()),
        };
        let (out, signals) = fly_period(&mut self.pilot, &mut self.acc, &self.m, None, &basis, dt);
        self.saturated_ticks += usize::from(out.limits.iter().any(|l| l.any()));
        self.extras.max_pitch = self.extras.max_pitch.max(truth[1].abs());
        if spec.record {
            self.samples.push(Sample {
                t: self.m.t,
                angles: [truth[0], truth[1], truth[2]],
                references: signals.references,
                errors: signals.errors,
                controls: signals.controls,
                rotors: [signals.rotors.0, signals.rotors.1],
                weights: self.pilot.weights(),
            });
        }
        self.late
            .push_back((out.front * spec.loop_gain, out.back * spec.loop_gain));
        if self.late.len() > spec.extra_delay {
            self.late.pop_front().unwrap_or_default()
        } else {
            (0.0, 0.0) // the rotors at rest until the first delayed command arrives
        }
    }

    /// The figures after `ticks` periods.
    fn finish(mut self, ticks: usize) -> (RunResult, RunExtras) {
        self.extras.saturated = self.saturated_ticks as f64 / ticks.max(1) as f64;
        (
            RunResult {
                metrics: self.acc.finish(),
                samples: self.samples,
                weight_axes: self.pilot.weight_axes(),
            },
            self.extras,
        )
    }
}
