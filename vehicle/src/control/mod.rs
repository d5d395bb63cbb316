//! The control library: pure functions and plain structs, no clock, no I/O.
//!
//! Every controller implements [`Controller`]: it takes an [`Observation`] (measured angles,
//! measured or estimated rates, the time) and the [`Reference`] (ε*, ψ* with their first two
//! derivatives) and returns rotor forces plus the diagnostic signals the paper plots
//! ([`Output`]). The controllers built on the paper's decoupling autopilot (eqs 2–6) only
//! provide three single-axis laws ([`AxisLaw`]); [`autopilot::Decoupled`] turns them into a
//! [`Controller`]. Which controller is a [`kind::ControllerKind`] (the names the CLIs,
//! gains files and tables use, parsed once at the edge); [`registry::build`] makes it from
//! the [`registry::Gains`].
//!
//! Saturation is reported, never inferred: the autopilot tells each law which limit was active
//! on its output ([`Limits`]) instead of a value rebuilt from the rotor forces. No derived float
//! is compared exactly in this module's code (clippy's `float_cmp` is enabled for it; unit tests
//! may still assert exact values where bit-identity is the property under test).

#![cfg_attr(not(test), warn(clippy::float_cmp))]

pub(crate) mod adaptive;
pub(crate) mod asmc;
pub(crate) mod autopilot;
pub(crate) mod estimator;
pub(crate) mod fuzzy;
pub(crate) mod hover;
pub(crate) mod it2;
pub(crate) mod kind;
pub(crate) mod lqr;
pub(crate) mod lyapunov;
pub(crate) mod pid;
pub(crate) mod reference;
pub mod registry;
pub mod spec;

use serde::{Deserialize, Serialize};

/// Axis order used in every `[f64; 3]` of the control library: ε, θ, ψ.
pub const ELEVATION: usize = 0;
/// Pitch θ.
pub const PITCH: usize = 1;
/// Travel ψ.
pub const TRAVEL: usize = 2;

/// A reference signal and its first two time derivatives (x*, ẋ*, ẍ*), rad, rad/s, rad/s².
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RefPoint {
    /// x*, rad.
    pub pos: f64,
    /// ẋ*, rad/s.
    pub vel: f64,
    /// ẍ*, rad/s².
    pub acc: f64,
}

/// References for the two commanded axes; the pitch reference θ* is the autopilot's own.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// ε*.
    pub elevation: RefPoint,
    /// ψ*.
    pub travel: RefPoint,
}

/// What a controller is given each control tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Time since start, s.
    pub t: f64,
    /// Measured angles ε, θ, ψ, rad (travel unwrapped).
    pub angles: [f64; 3],
    /// Angular rates ε̇, θ̇, ψ̇, rad/s: measured where the plant provides them, else estimated.
    pub rates: [f64; 3],
    /// cos ε of `angles` (libm), taken once per tick for everyone who needs it (the
    /// autopilot's eqs 5–6, gravity regressors, the hover estimate): build with
    /// [`Observation::new`] so that it matches the angle.
    pub cos_elevation: f64,
}

impl Observation {
    /// The observation of `angles` and `rates` at time `t`, with their cos ε.
    pub fn new(t: f64, angles: [f64; 3], rates: [f64; 3]) -> Self {
        Self {
            t,
            angles,
            rates,
            cos_elevation: angles[ELEVATION].cos(),
        }
    }
}

impl Default for Observation {
    /// At rest at zero angles (cos ε = 1).
    fn default() -> Self {
        Self::new(0.0, [0.0; 3], [0.0; 3])
    }
}

/// Why a controller's output was replaced by the safe output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fault {
    /// The law produced a NaN or infinite value.
    NonFinite,
}

/// Which limits were active on one axis's output when the autopilot applied it this tick:
/// `upper` when what was applied is below what the law asked for (a limit from above: the
/// signal saturation, the pitch-command limit, a rotor at its maximum, ...), `lower` when it
/// is above. Both may be set at once (e.g. both rotors at their maximum on the differential).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Limits {
    /// A limit held the output below the law's value.
    pub upper: bool,
    /// A limit held the output above the law's value.
    pub lower: bool,
}

impl Limits {
    /// No limit active.
    pub const FREE: Self = Self {
        upper: false,
        lower: false,
    };

    /// The limits of a symmetric saturation at ±`limit` on `raw`.
    pub fn of_saturation(raw: f64, limit: f64) -> Self {
        Self {
            upper: raw > limit,
            lower: raw < -limit,
        }
    }

    /// Whether any limit is active.
    pub fn any(self) -> bool {
        self.upper || self.lower
    }

    /// Both sets of limits.
    pub fn union(self, other: Self) -> Self {
        Self {
            upper: self.upper || other.upper,
            lower: self.lower || other.lower,
        }
    }

    /// The same limits seen through a factor of sign `sign` (< 0 swaps upper and lower;
    /// 0 means the output has no effect: no limit).
    pub fn through(self, sign: f64) -> Self {
        if sign > 0.0 {
            self
        } else if sign < 0.0 {
            Self {
                upper: self.lower,
                lower: self.upper,
            }
        } else {
            Self::FREE
        }
    }

    /// Whether changing the law's output by `delta` pushes it further into an active limit
    /// (the test of conditional integration / adaptation freeze).
    pub fn pushed_by(self, delta: f64) -> bool {
        (self.upper && delta > 0.0) || (self.lower && delta < 0.0)
    }
}

/// One control tick's result.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Output {
    /// Front rotor force command F_f, N.
    pub front: f64,
    /// Back rotor force command F_b, N.
    pub back: f64,
    /// Virtual input v1 = cos θ u1 (eq. 2a), N.
    pub v1: f64,
    /// Virtual input v2 = cos ε sin θ u1 (eq. 2b), N.
    pub v2: f64,
    /// Differential thrust u2 = F_f − F_b, N.
    pub u2: f64,
    /// The pitch reference θ* in use (eq. 6 after the command filter).
    pub pitch_ref: RefPoint,
    /// Tracking errors e = x − x* for ε, θ, ψ, rad.
    pub errors: [f64; 3],
    /// Set when the law's output was not usable and the safe output was sent instead.
    pub fault: Option<Fault>,
    /// Limits active on the outputs of the ε, θ, ψ laws (v1, u2, v2) this tick.
    pub limits: [Limits; 3],
}

/// A complete attitude controller: observation and reference in, rotor forces out.
pub trait Controller: Send {
    /// One control period of `dt` seconds.
    fn update(&mut self, obs: &Observation, reference: &Reference, dt: f64) -> Output;
    /// Forget all internal state (integrators, adapted weights, filters).
    fn reset(&mut self);
    /// Bumpless transfer: set internal state (integrators, weights) so that, given this
    /// observation and reference, the controller's output is as close as it can make it to
    /// `last`, the output of the controller it replaces. Default: no state to preset.
    fn handover(&mut self, _last: &Output, _obs: &Observation, _reference: &Reference) {}
    /// Adapted parameters for plots and telemetry (fuzzy weights, adaptive estimates),
    /// concatenated ε, θ, ψ; empty when the controller adapts nothing.
    fn weights(&self) -> Vec<f64> {
        Vec::new()
    }
    /// How many of [`Controller::weights`] belong to ε, θ, ψ (their sum is its length; each
    /// controller has its own counts, e.g. it2 with a gravity term on ε: 26, 25, 25).
    fn weight_axes(&self) -> [usize; 3] {
        [0; 3]
    }
}

/// What a single-axis law is given: error, error rate, reference, and the measured angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisInput {
    /// e = x − x*, rad.
    pub e: f64,
    /// ė = ẋ − ẋ*, rad/s.
    pub de: f64,
    /// The reference x*, ẋ*, ẍ*.
    pub reference: RefPoint,
    /// The measured angle x, rad.
    pub x: f64,
    /// Measured elevation ε (regressors need cos ε), rad.
    pub elevation: f64,
    /// cos ε of `elevation` ([`Observation::cos_elevation`]: taken once per tick).
    pub cos_elevation: f64,
}

impl Default for AxisInput {
    /// Zero error at zero angles (cos ε = 1).
    fn default() -> Self {
        Self {
            e: 0.0,
            de: 0.0,
            reference: RefPoint::default(),
            x: 0.0,
            elevation: 0.0,
            cos_elevation: 1.0,
        }
    }
}

/// A single-axis control law producing one of v1, v2 or u2 (eq. 19).
pub trait AxisLaw: Send {
    /// One control period; returns the unsaturated virtual input, N.
    fn update(&mut self, input: &AxisInput, dt: f64) -> f64;
    /// Tell the law which limits were active on its output this tick (anti-windup hook),
    /// called after every `update`.
    fn applied(&mut self, _limits: Limits) {}
    /// Forget integrators and adapted weights.
    fn reset(&mut self);
    /// Bumpless transfer: preset integrators/weights so that the next output for `input`
    /// is `value` as far as the law's structure allows. Default: nothing to preset.
    fn preset(&mut self, _input: &AxisInput, _value: f64) {}
    /// Adapted parameters, for plots.
    fn weights(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// One free gain of a controller, as the tuner sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FreeGain {
    /// Dotted path of the field, e.g. `elevation.k`.
    pub name: String,
    /// Present value.
    pub value: f64,
    /// Smallest value the tuner may try.
    pub min: f64,
    /// Largest value the tuner may try.
    pub max: f64,
    /// Search on a logarithmic scale (gains spanning decades).
    pub log: bool,
}

/// A controller configuration whose free gains an automatic tuner may adjust.
pub trait Tunable {
    /// The gains the tuner may change, with their search ranges, in a fixed order.
    fn free_gains(&self) -> Vec<FreeGain>;
    /// Set the gains in the order of [`Tunable::free_gains`]; `values.len()` equals its length
    /// (callers go through [`Tunable::try_set_free_gains`], which checks it).
    fn set_free_gains(&mut self, values: &[f64]);

    /// [`Tunable::set_free_gains`], refusing a slice whose length is not the number of free
    /// gains (a partial update would leave the other gains silently as they were).
    fn try_set_free_gains(&mut self, values: &[f64]) -> Result<(), WrongGainCount> {
        let expected = self.free_gains().len();
        if values.len() != expected {
            return Err(WrongGainCount {
                expected,
                got: values.len(),
            });
        }
        self.set_free_gains(values);
        Ok(())
    }
}

/// A list of free gains of the wrong length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{got} free gain values for a controller with {expected} free gains")]
pub struct WrongGainCount {
    /// The controller's number of free gains.
    pub expected: usize,
    /// The number given.
    pub got: usize,
}
