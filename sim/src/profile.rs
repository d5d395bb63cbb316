//! Simulation profiles: how realistic the sensors, rotors and mechanics are.
//!
//! A profile is data (a TOML file), not a code path: `paper` is the paper's idealised setting
//! and `rig` a Quanser-like laboratory rig; both ship in `sim/profiles/` and are embedded in
//! the binary. See `docs/simulator.md` for where each number comes from.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::invalid;
use crate::{SimError, toml_io};

/// Built-in profiles (`sim/profiles/<name>.toml`); each name matches its file's `name` field.
const BUILTINS: (&[&str], &[&str]) = toml_io::builtins!("profiles": "paper", "rig");

impl toml_io::DataFile for Profile {
    const KIND: &'static str = "profile";
    const NAMES: &'static [&'static str] = BUILTINS.0;
    const TEXTS: &'static [&'static str] = BUILTINS.1;
    fn validate(&self) -> Result<(), SimError> {
        Profile::validate(self)
    }
}

/// One simulation profile. Angles in rad, forces in N, times in s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Short name, e.g. `rig`.
    pub name: String,
    /// One line saying what the profile stands for.
    pub description: String,
    /// Rate of the RK4 physics, Hz. Each `step(dt)` runs `max(1, round(dt · rate))`
    /// equal sub-steps. Default 1000 (1 kHz physics under 100 Hz control).
    #[serde(default = "default_physics_rate")]
    pub physics_rate_hz: f64,
    /// What the sensors report.
    pub sensors: SensorConfig,
    /// Rotor thrust limits and lag.
    #[serde(default)]
    pub rotors: RotorConfig,
    /// Hard mechanical stops on elevation and pitch; `None` = free rotation.
    #[serde(default)]
    pub stops: Option<Stops>,
    /// Initial angles ε, θ, ψ, rad (at rest).
    pub initial: [f64; 3],
}

/// Sensor model: encoder quantisation, Gaussian noise, and whether rates are measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Encoder counts per revolution for ε, θ, ψ; `None` (omitted) = exact angles.
    #[serde(default)]
    pub counts_per_rev: Option<[u32; 3]>,
    /// Standard deviation of seeded Gaussian noise added to each angle, rad (0 = none).
    #[serde(default)]
    pub noise_std: [f64; 3],
    /// Whether the true angular rates are reported (paper: yes; a real rig: no).
    pub rates_available: bool,
}

/// Rotor model: each rotor's force is clamped to `[thrust_min, thrust_max]` and then follows
/// the command through a first-order lag of time constant `lag_tau`.
///
/// Unlimited thrust is written by omitting the limit or as `inf` / `-inf` (TOML floats).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorConfig {
    /// Lowest force one rotor can produce, N (negative = reverse thrust). Default −∞.
    #[serde(default = "neg_inf")]
    pub thrust_min: f64,
    /// Highest force one rotor can produce, N. Default +∞.
    #[serde(default = "pos_inf")]
    pub thrust_max: f64,
    /// Time constant of the first-order rotor lag, s (0 = the force follows instantly).
    #[serde(default)]
    pub lag_tau: f64,
}

impl Default for RotorConfig {
    fn default() -> Self {
        Self {
            thrust_min: f64::NEG_INFINITY,
            thrust_max: f64::INFINITY,
            lag_tau: 0.0,
        }
    }
}

/// Inelastic hard stops, rad. At a stop the angle is clamped and the rate into the stop
/// zeroed, so a helicopter resting on the table stays there with zero rate until the
/// rotors lift it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stops {
    /// Lowest elevation (the table), rad.
    pub elevation_min: f64,
    /// Highest elevation, rad.
    pub elevation_max: f64,
    /// Lowest pitch, rad.
    pub pitch_min: f64,
    /// Highest pitch, rad.
    pub pitch_max: f64,
}

fn default_physics_rate() -> f64 {
    1000.0
}
fn neg_inf() -> f64 {
    f64::NEG_INFINITY
}
fn pos_inf() -> f64 {
    f64::INFINITY
}

impl Profile {
    /// A built-in profile by name (see [`Profile::builtin_names`]).
    pub fn builtin(name: &str) -> Result<Profile, SimError> {
        toml_io::builtin(name)
    }

    /// Names of the built-in profiles: `paper`, `rig`.
    pub fn builtin_names() -> &'static [&'static str] {
        BUILTINS.0
    }

    /// Load and validate a profile from a TOML file (which may `extends` a built-in).
    pub fn load(path: &Path) -> Result<Profile, SimError> {
        toml_io::load(path)
    }

    /// Parse and validate a profile from TOML text.
    pub fn from_toml_str(s: &str) -> Result<Profile, SimError> {
        toml_io::parse(s, "<string>")
    }

    /// A built-in name if it is one, otherwise a path to a TOML file.
    pub fn resolve(name_or_path: &str) -> Result<Profile, SimError> {
        toml_io::resolve(name_or_path)
    }

    /// Check every value: finite where it must be, positive rates and counts, ordered limits
    /// that contain 0 N (a rotor at rest), stops that contain the initial angles.
    pub fn validate(&self) -> Result<(), SimError> {
        let owner = format!("profile {}", self.name);
        let o = owner.as_str();
        if self.name.trim().is_empty() {
            return Err(invalid(o, "name", "\"\"", "a non-empty name"));
        }
        let rate = self.physics_rate_hz;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(invalid(o, "physics_rate_hz", rate, "a finite rate > 0 Hz"));
        }
        if let Some(counts) = self.sensors.counts_per_rev {
            for (axis, c) in AXES.iter().zip(counts) {
                if c == 0 {
                    let f = format!("sensors.counts_per_rev[{axis}]");
                    return Err(invalid(o, f, c, "at least 1 count per revolution"));
                }
            }
        }
        for (axis, s) in AXES.iter().zip(self.sensors.noise_std) {
            if !(s.is_finite() && s >= 0.0) {
                let f = format!("sensors.noise_std[{axis}]");
                return Err(invalid(o, f, s, "a finite standard deviation ≥ 0 rad"));
            }
        }
        let r = &self.rotors;
        if r.thrust_min.is_nan() || r.thrust_min > 0.0 {
            return Err(invalid(
                o,
                "rotors.thrust_min",
                r.thrust_min,
                "≤ 0 N or -inf",
            ));
        }
        if r.thrust_max.is_nan() || r.thrust_max < 0.0 {
            return Err(invalid(
                o,
                "rotors.thrust_max",
                r.thrust_max,
                "≥ 0 N or inf",
            ));
        }
        if r.thrust_min >= r.thrust_max {
            let v = format!("{} (thrust_min = {})", r.thrust_max, r.thrust_min);
            return Err(invalid(
                o,
                "rotors.thrust_max",
                v,
                "greater than thrust_min",
            ));
        }
        if !(r.lag_tau.is_finite() && r.lag_tau >= 0.0) {
            return Err(invalid(
                o,
                "rotors.lag_tau",
                r.lag_tau,
                "a finite time ≥ 0 s",
            ));
        }
        for (axis, a) in AXES.iter().zip(self.initial) {
            if !a.is_finite() {
                return Err(invalid(
                    o,
                    format!("initial[{axis}]"),
                    a,
                    "a finite angle, rad",
                ));
            }
        }
        if let Some(s) = &self.stops {
            s.validate(o, &self.initial)?;
        }
        Ok(())
    }
}

/// Axis names in `[f64; 3]` order, for error messages.
const AXES: [&str; 3] = ["elevation", "pitch", "travel"];

impl Stops {
    fn validate(&self, o: &str, initial: &[f64; 3]) -> Result<(), SimError> {
        let pairs = [
            (
                "elevation",
                self.elevation_min,
                self.elevation_max,
                initial[0],
            ),
            ("pitch", self.pitch_min, self.pitch_max, initial[1]),
        ];
        for (axis, lo, hi, init) in pairs {
            for (end, v) in [("min", lo), ("max", hi)] {
                if !v.is_finite() {
                    let f = format!("stops.{axis}_{end}");
                    return Err(invalid(
                        o,
                        f,
                        v,
                        "a finite angle, rad (omit [stops] for none)",
                    ));
                }
            }
            if lo >= hi {
                let f = format!("stops.{axis}_max");
                let v = format!("{hi} ({axis}_min = {lo})");
                return Err(invalid(o, f, v, format!("greater than stops.{axis}_min")));
            }
            if !(lo..=hi).contains(&init) {
                let f = format!("initial[{axis}]");
                return Err(invalid(
                    o,
                    f,
                    init,
                    format!("within the stops [{lo}, {hi}] rad"),
                ));
            }
        }
        Ok(())
    }
}
