//! The simulator: the plant of eqs (1a)–(1c) with a profile's rotors, stops and sensors
//! around it, stepped one control period at a time.
//!
//! Each `step(front, back, dt)` holds the commanded rotor forces over `dt` and runs
//! `max(1, round(dt · physics_rate_hz))` equal RK4 sub-steps. Per sub-step, in this order:
//! pending displacement disturbances are applied, the rotor forces move towards the (limited)
//! command through the first-order lag, one RK4 step integrates the model with the rotors'
//! mean force over the sub-step plus active acceleration disturbances, and the hard stops are
//! enforced. `measure` returns what the rig's sensors would. Nothing here reads a clock or
//! global randomness: the same seed and inputs give the same numbers bit for bit.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::model::{ELEVATION, Model, PITCH, Trig};
use crate::profile::{RotorConfig, SensorConfig, Stops};
use crate::scenario::{Disturbance, DisturbanceKind};
use crate::{HeliParams, Inputs, Profile, SimError, State};

/// Most sub-steps one `step` may run (10⁴ s at 1 kHz): bounds the work of a single call.
pub const MAX_SUBSTEPS: u64 = 10_000_000;

/// Tolerance when comparing a disturbance's time with a sub-step's start time, s. Sim time
/// is a sum of floating-point periods (200 × 0.01 s is not exactly 2 s), so without it a
/// disturbance meant for 2 s could slip one sub-step late.
const TIME_EPS: f64 = 1e-9;

/// Sub-steps the sine and cosine of ε and θ are carried across steps before libm gives them
/// afresh, at the start of the first step that begins with at least this many carried: a chain
/// is at most 63 + n sub-steps for n per step (73 at 1 kHz / 100 Hz, re-anchored every 7th
/// period; 163 at 10 Hz control). Each carried sub-step adds at most about an ulp; over the
/// 73-step chain they stay within 10⁻¹⁴ of libm's (property-tested in `model`; measured
/// 2·10⁻¹⁵ after 100 steps), and the two `sincos` calls are paid once every 7 periods at
/// 1 kHz / 100 Hz instead of every one.
pub const REANCHOR_SUBSTEPS: u32 = 64;

/// What the sensors report at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Sim time, s.
    pub t: f64,
    /// Measured ε, θ, ψ, rad; travel is unwrapped (multi-turn).
    pub angles: [f64; 3],
    /// True ε̇, θ̇, ψ̇, rad/s, only when the profile's `sensors.rates_available` is true.
    pub rates: Option<[f64; 3]>,
}

/// A disturbance and whether it has already been applied (for displacements).
#[derive(Debug, Clone, Copy)]
struct Scheduled {
    d: Disturbance,
    applied: bool,
}

/// The simulated helicopter. See the module doc for what a step does.
#[derive(Debug, Clone)]
pub struct Simulator {
    params: HeliParams,
    /// `params` folded for the integrator (built once: the parameters never change).
    model: Model,
    physics_rate_hz: f64,
    sensors: SensorConfig,
    rotors: RotorConfig,
    stops: Option<Stops>,
    /// Angles at which the encoders read exactly (where they were reset): `profile.initial`.
    encoder_zero: [f64; 3],
    state: State,
    t: f64,
    /// Actual (limited, lagged) rotor forces F_f, F_b, N.
    forces: (f64, f64),
    rng: ChaCha8Rng,
    noise: [Option<Normal<f64>>; 3],
    disturbances: Vec<Scheduled>,
    nonfinite_commands: u64,
    rejected_steps: u64,
    /// The last accepted step length (its bits) and what it gave: sub-steps, their length
    /// and the rotor-lag weights (a control loop steps by the same period every time).
    last_period: Option<(u64, Period)>,
    /// sin/cos of ε and θ of `state` as the last step left them, and for how many sub-steps
    /// they have been carried since libm gave them (`None`: ask libm).
    carried: Option<(Trig, u32)>,
}

/// One step in progress: what its sub-steps share and where they are.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sweep {
    /// Sub-steps and their length, s.
    pub n: u64,
    pub h: f64,
    /// The rotor-lag weights ([`Simulator::lag_weights`]).
    pub lag: Option<(f64, f64)>,
    /// The rotor command held, within the limits, N.
    pub target: (f64, f64),
    /// The step's start time, s.
    pub t0: f64,
    /// The state and its sine and cosine of ε and θ.
    pub x: State,
    pub trig: Trig,
    /// Sub-steps `trig` was carried over before this step.
    pub carried: u32,
    /// The sub-step from which `trig` was given afresh by libm, if any.
    pub fresh_from: Option<u64>,
    /// The acceleration disturbances summed, rad/s², and until when they hold, s.
    pub accel: [f64; 3],
    pub accel_until: f64,
    /// A displacement disturbance is still to be applied.
    pub pending: bool,
    /// The next sub-step's index as a float (exact: n ≤ MAX_SUBSTEPS < 2⁵³), counted rather
    /// than converted from the integer (five instructions without AVX-512).
    pub fi: f64,
}

/// What a step of one length needs that depends only on that length.
#[derive(Debug, Clone, Copy)]
struct Period {
    n: u64,
    h: f64,
    lag: Option<(f64, f64)>,
}

impl Simulator {
    /// A simulator at rest at `profile.initial`, rotors at 0 N, time 0, noise seeded by
    /// `seed`. It trusts its arguments; use [`Simulator::try_new`] to validate them first.
    pub fn new(params: HeliParams, profile: &Profile, seed: u64) -> Simulator {
        let noise = profile.sensors.noise_std.map(|s| {
            if s.is_finite() && s > 0.0 {
                Normal::new(0.0, s).ok()
            } else {
                None
            }
        });
        let [e, th, ps] = profile.initial;
        let mut sim = Simulator {
            params,
            model: Model::new(&params),
            physics_rate_hz: profile.physics_rate_hz,
            sensors: profile.sensors.clone(),
            rotors: profile.rotors.clone(),
            stops: profile.stops,
            encoder_zero: profile.initial,
            state: [e, th, ps, 0.0, 0.0, 0.0],
            t: 0.0,
            forces: (0.0, 0.0),
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise,
            disturbances: Vec::new(),
            nonfinite_commands: 0,
            rejected_steps: 0,
            last_period: None,
            carried: None,
        };
        sim.forces = (sim.limit(0.0), sim.limit(0.0));
        sim
    }

    /// [`Simulator::new`] after validating `params` and `profile`.
    pub fn try_new(params: HeliParams, profile: &Profile, seed: u64) -> Result<Self, SimError> {
        params.validate().map_err(SimError::Params)?;
        profile.validate()?;
        Ok(Self::new(params, profile, seed))
    }

    /// Start from `state` instead (angles clamped into the stops, rates into them zeroed).
    pub fn with_state(mut self, state: State) -> Self {
        self.state = state;
        self.enforce_stops();
        self.carried = None;
        self
    }

    /// Start with the rotors already producing these forces (clamped to the limits), N.
    pub fn with_rotor_forces(mut self, front: f64, back: f64) -> Self {
        self.forces = (
            self.limit(finite_or_zero(front)),
            self.limit(finite_or_zero(back)),
        );
        self
    }

    /// Replace the disturbance schedule. Each takes effect at the first physics sub-step
    /// starting at or after its time; a displacement whose time has already passed is
    /// applied at the next sub-step, once.
    pub fn set_disturbances(&mut self, d: Vec<Disturbance>) {
        self.disturbances = d
            .into_iter()
            .map(|d| Scheduled { d, applied: false })
            .collect();
    }

    /// Hold the commanded rotor forces `front`, `back` (N) over `dt` seconds. Non-finite
    /// commands are treated as 0 N and counted ([`Simulator::nonfinite_commands`]); a `dt`
    /// that [`Simulator::try_step`] refuses leaves the simulator unchanged and is counted
    /// ([`Simulator::rejected_steps`]).
    pub fn step(&mut self, front: f64, back: f64, dt: f64) {
        if self.try_step(front, back, dt).is_err() {
            self.rejected_steps += 1;
        }
    }

    /// [`Simulator::step`], but a `dt` that is not finite and > 0, or that would need more
    /// than [`MAX_SUBSTEPS`] sub-steps, is an error.
    pub fn try_step(&mut self, front: f64, back: f64, dt: f64) -> Result<(), SimError> {
        let mut sweep = self.begin_step(front, back, dt)?;
        for i in 0..sweep.n {
            self.substep(&mut sweep, i);
        }
        self.end_step(sweep, dt);
        Ok(())
    }

    /// The start of a step of `dt` seconds with the rotor commands `front`, `back`: what its
    /// sub-steps share ([`Sweep`]).
    #[inline(always)]
    pub(crate) fn begin_step(&mut self, front: f64, back: f64, dt: f64) -> Result<Sweep, SimError> {
        let Period { n, h, lag } = self.period(dt)?;
        let command = (self.sanitise(front), self.sanitise(back));
        // sin/cos of ε and θ, carried from sub-step to sub-step by the integrator, and from
        // step to step: libm again only every REANCHOR_SUBSTEPS sub-steps, or after a
        // displacement or a stop moved an angle.
        let (trig, carried) = match self.carried.take() {
            Some((trig, k)) if k < REANCHOR_SUBSTEPS => (trig, k),
            _ => (Trig::of(&self.state), 0),
        };
        Ok(Sweep {
            n,
            h,
            lag,
            // The command held over the step, within the rotor limits (once, not per sub-step).
            target: (self.limit(command.0), self.limit(command.1)),
            t0: self.t,
            x: self.state,
            trig,
            carried,
            fresh_from: None,
            accel: [0.0; 3],
            accel_until: f64::NEG_INFINITY,
            pending: self
                .disturbances
                .iter()
                .any(|s| !s.applied && matches!(s.d.kind, DisturbanceKind::Displacement { .. })),
            fi: 0.0,
        })
    }

    /// Sub-step `i` of a step (the module doc's order: displacements, rotors, RK4, stops).
    #[inline(always)]
    pub(crate) fn substep(&mut self, s: &mut Sweep, i: u64) {
        // Start time of this sub-step, computed from t0 so rounding does not accumulate.
        let tk = s.t0 + s.fi * s.h;
        s.fi += 1.0;
        if s.pending {
            self.state = s.x;
            if self.apply_displacements(tk) {
                s.trig = Trig::of(&self.state);
                s.fresh_from = Some(i);
            }
            s.x = self.state;
        }
        self.update_accel(s, tk);
        let (front, back) = self.advance_rotors(s.target, s.lag);
        let u = Inputs {
            front,
            back,
            accel_disturbance: s.accel,
        };
        (s.x, s.trig) = self.model.rk4_step_trig(&s.x, &s.trig, &u, s.h);
        if self.stops.is_some_and(|st| clamp_stops(&mut s.x, &st)) {
            s.trig = Trig::of(&s.x);
            s.fresh_from = Some(i + 1);
        }
    }

    /// Sum the acceleration disturbances again when the sub-step starting at `tk` reaches
    /// one's start or end (they are piecewise constant: the same values as summing every
    /// sub-step).
    #[inline(always)]
    pub(crate) fn update_accel(&self, s: &mut Sweep, tk: f64) {
        if tk >= s.accel_until {
            s.accel = self.disturbance_accel(tk);
            s.accel_until = self.next_accel_change(tk);
        }
    }

    /// The end of a step begun by [`Simulator::begin_step`] after its `s.n` sub-steps.
    #[inline(always)]
    pub(crate) fn end_step(&mut self, s: Sweep, dt: f64) {
        self.state = s.x;
        // Sub-steps carried at the end: `carried + n`, or fewer after a re-anchor at
        // sub-step i.
        let carried = match s.fresh_from {
            Some(i) => s.n - i,
            None => u64::from(s.carried) + s.n,
        };
        self.carried = Some((s.trig, u32::try_from(carried).unwrap_or(u32::MAX)));
        self.t = s.t0 + dt;
    }

    /// The folded model (for the packed step of [`crate::lanes`]).
    pub(crate) fn model(&self) -> &Model {
        &self.model
    }

    /// The mechanical stops, if any.
    pub(crate) fn stops(&self) -> Option<Stops> {
        self.stops
    }

    /// The actual rotor forces, to be replaced by `forces` (the packed step's).
    pub(crate) fn set_rotor_forces(&mut self, forces: (f64, f64)) {
        self.forces = forces;
    }

    /// The sub-steps of a step of `dt` seconds, computed again only when `dt` changes.
    fn period(&mut self, dt: f64) -> Result<Period, SimError> {
        if let Some((bits, p)) = self.last_period
            && bits == dt.to_bits()
        {
            return Ok(p);
        }
        let n = self.substeps(dt)?;
        let h = dt / n as f64;
        let p = Period {
            n,
            h,
            lag: self.lag_weights(h),
        };
        self.last_period = Some((dt.to_bits(), p));
        Ok(p)
    }

    /// Number of RK4 sub-steps a step of `dt` seconds runs: `max(1, round(dt · rate))`.
    pub fn substeps(&self, dt: f64) -> Result<u64, SimError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::Step {
                dt,
                reason: "the period must be finite and > 0 s".into(),
            });
        }
        let n = (dt * self.physics_rate_hz).round();
        if n > MAX_SUBSTEPS as f64 {
            return Err(SimError::Step {
                dt,
                reason: format!(
                    "it needs {n} sub-steps at {} Hz; at most {MAX_SUBSTEPS} are run per step",
                    self.physics_rate_hz
                ),
            });
        }
        Ok((n as u64).max(1))
    }

    /// What the sensors report now. Angles: the true angle plus seeded Gaussian noise
    /// (`noise_std`), then, with encoders, rounded to the nearest count counted from the
    /// encoder zero (`profile.initial`): `zero + round((angle − zero) / q) · q`,
    /// `q = 2π / counts_per_rev`. Rates: the true rates, only if the profile provides them.
    /// Exact under `paper`.
    pub fn measure(&mut self) -> Measurement {
        let mut angles = [0.0; 3];
        for (i, out) in angles.iter_mut().enumerate() {
            let mut a = self.state[i];
            if let Some(n) = &self.noise[i] {
                a += n.sample(&mut self.rng);
            }
            if let Some(counts) = self.sensors.counts_per_rev {
                let q = std::f64::consts::TAU / f64::from(counts[i].max(1));
                let zero = self.encoder_zero[i];
                a = zero + ((a - zero) / q).round() * q;
            }
            *out = a;
        }
        let rates = self
            .sensors
            .rates_available
            .then(|| [self.state[3], self.state[4], self.state[5]]);
        Measurement {
            t: self.t,
            angles,
            rates,
        }
    }

    /// The true state ε, θ, ψ, ε̇, θ̇, ψ̇ (for evaluation only; a controller must use
    /// [`Simulator::measure`]).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Sim time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The actual rotor forces (F_f, F_b) after limits and lag, N.
    pub fn rotor_forces(&self) -> (f64, f64) {
        self.forces
    }

    /// The plant's physical parameters.
    pub fn params(&self) -> &HeliParams {
        &self.params
    }

    /// How many non-finite rotor commands were replaced by 0 N so far.
    pub fn nonfinite_commands(&self) -> u64 {
        self.nonfinite_commands
    }

    /// How many `step` calls were refused (bad `dt`) so far.
    pub fn rejected_steps(&self) -> u64 {
        self.rejected_steps
    }

    fn sanitise(&mut self, command: f64) -> f64 {
        if command.is_finite() {
            command
        } else {
            self.nonfinite_commands += 1;
            0.0
        }
    }

    /// Clamp a force into the rotor limits. `max`/`min` rather than `clamp`, which panics on
    /// an unordered range (possible only with an unvalidated profile).
    fn limit(&self, force: f64) -> f64 {
        force
            .max(self.rotors.thrust_min)
            .min(self.rotors.thrust_max)
    }

    /// The rotor lag's weights over a sub-step of `h` seconds, (e^(−h/τ), (τ/h)(1 − e^(−h/τ)));
    /// `None` without a lag. Computed once per `step`, not per sub-step (one `exp` saved each).
    fn lag_weights(&self, h: f64) -> Option<(f64, f64)> {
        let tau = self.rotors.lag_tau;
        if !(tau.is_finite() && tau > 0.0) {
            return None;
        }
        let decay = (-h / tau).exp();
        Some((decay, tau / h * (1.0 - decay)))
    }

    /// Move the rotor forces towards `target` over one sub-step and return their mean over
    /// it (what the RK4 step holds constant); see [`rotor_step`].
    fn advance_rotors(&mut self, target: (f64, f64), lag: Option<(f64, f64)>) -> (f64, f64) {
        let (forces, mean) = rotor_step(self.forces, target, lag);
        self.forces = forces;
        mean
    }

    /// Apply, once, every displacement whose time has come by `tk`; whether any was.
    fn apply_displacements(&mut self, tk: f64) -> bool {
        let mut moved = false;
        for s in &mut self.disturbances {
            if let DisturbanceKind::Displacement { magnitude } = s.d.kind
                && !s.applied
                && tk >= s.d.t - TIME_EPS
            {
                self.state[s.d.axis.index()] += magnitude;
                s.applied = true;
                moved = true;
            }
        }
        if moved {
            self.enforce_stops();
        }
        moved
    }

    /// Sum of the acceleration disturbances active during the sub-step starting at `tk`.
    fn disturbance_accel(&self, tk: f64) -> [f64; 3] {
        let mut acc = [0.0; 3];
        for s in &self.disturbances {
            if let DisturbanceKind::Acceleration {
                magnitude,
                duration,
            } = s.d.kind
            {
                let started = tk >= s.d.t - TIME_EPS;
                let running = duration.is_none_or(|d| tk < s.d.t + d - TIME_EPS);
                if started && running {
                    acc[s.d.axis.index()] += magnitude;
                }
            }
        }
        acc
    }

    /// The first time after `tk` at which [`Simulator::disturbance_accel`] can change (an
    /// acceleration disturbance starts or ends, with the same tolerance); ∞ if none.
    fn next_accel_change(&self, tk: f64) -> f64 {
        let mut next = f64::INFINITY;
        for s in &self.disturbances {
            if let DisturbanceKind::Acceleration { duration, .. } = s.d.kind {
                let start = s.d.t - TIME_EPS;
                let end = duration.map_or(f64::INFINITY, |d| s.d.t + d - TIME_EPS);
                for edge in [start, end] {
                    if edge > tk && edge < next {
                        next = edge;
                    }
                }
            }
        }
        next
    }

    /// Inelastic stops: clamp the angle and zero the rate into the stop; whether an angle
    /// was clamped.
    fn enforce_stops(&mut self) -> bool {
        self.stops.is_some_and(|s| clamp_stops(&mut self.state, &s))
    }
}

/// The rotor forces after one sub-step towards `target` (the command within the rotor
/// limits) and their mean over it; `lag` from [`Simulator::lag_weights`], `None`: instant.
///
/// First-order lag τ Ḟ = F_cmd − F, solved exactly for a held command:
/// F(h) = F_cmd + (F₀ − F_cmd) e^(−h/τ); its mean over [0, h] is
/// F_cmd + (F₀ − F_cmd) (τ/h)(1 − e^(−h/τ)), so the impulse per sub-step is exact.
#[inline(always)]
pub(crate) fn rotor_step(
    (f0, b0): (f64, f64),
    target: (f64, f64),
    lag: Option<(f64, f64)>,
) -> ((f64, f64), (f64, f64)) {
    let Some((decay, mean_weight)) = lag else {
        return (target, target);
    };
    (
        (
            target.0 + (f0 - target.0) * decay,
            target.1 + (b0 - target.1) * decay,
        ),
        (
            target.0 + (f0 - target.0) * mean_weight,
            target.1 + (b0 - target.1) * mean_weight,
        ),
    )
}

/// Clamp `x` into the stops `s` ([`Simulator::enforce_stops`]); whether an angle was clamped.
pub(crate) fn clamp_stops(x: &mut State, s: &Stops) -> bool {
    let e = clamp_axis(x, ELEVATION, s.elevation_min, s.elevation_max);
    let p = clamp_axis(x, PITCH, s.pitch_min, s.pitch_max);
    e || p
}

/// Clamp axis `i` into [lo, hi], zeroing its rate into the stop; whether it was clamped.
fn clamp_axis(x: &mut State, i: usize, lo: f64, hi: f64) -> bool {
    if x[i] < lo {
        x[i] = lo;
        x[i + 3] = x[i + 3].max(0.0);
        true
    } else if x[i] > hi {
        x[i] = hi;
        x[i + 3] = x[i + 3].min(0.0);
        true
    } else {
        false
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotor_mean_force_is_the_exact_average_of_the_lag() {
        let profile = Profile::builtin("rig").unwrap();
        let tau = profile.rotors.lag_tau;
        let mut s = Simulator::new(HeliParams::default(), &profile, 0).with_rotor_forces(0.5, 0.0);
        let h = 0.004;
        let lag = s.lag_weights(h);
        let (mean, _) = s.advance_rotors((2.0, 1.0), lag);
        // Midpoint rule on F(t) = 2 + (0.5 − 2) e^(−t/τ) over [0, h].
        let n = 10_000;
        let integral: f64 = (0..n)
            .map(|i| {
                let t = (i as f64 + 0.5) * h / n as f64;
                2.0 + (0.5 - 2.0) * (-t / tau).exp()
            })
            .sum::<f64>()
            / n as f64;
        assert!((mean - integral).abs() < 1e-9, "{mean} vs {integral}");
        let end = 2.0 + (0.5 - 2.0) * (-h / tau).exp();
        assert!((s.rotor_forces().0 - end).abs() < 1e-12);
    }
}
