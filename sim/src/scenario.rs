//! Test scenarios: the paper's four tests (nominal, mass ×2, mass ×0.5, step disturbances)
//! as data files in `sim/scenarios/`, embedded for [`Scenario::builtin`].
//!
//! A scenario says what happens to the plant (parameter changes, disturbances) and which
//! set-point steps the vehicle side feeds its reference filter; it says nothing about
//! sensors or rotors (that is the [`crate::Profile`]). Readings of the paper's ambiguous
//! "mass" and "disturbance" tests are documented in `docs/simulator.md`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::invalid;
use crate::{HeliParams, SimError, toml_io};

/// Built-in scenarios (`sim/scenarios/<name>.toml`): the paper's four tests, in its order.
const BUILTINS: (&[&str], &[&str]) =
    toml_io::builtins!("scenarios": "nominal", "mass-double", "mass-half", "disturbance");

impl toml_io::DataFile for Scenario {
    const KIND: &'static str = "scenario";
    const NAMES: &'static [&'static str] = BUILTINS.0;
    const TEXTS: &'static [&'static str] = BUILTINS.1;
    fn validate(&self) -> Result<(), SimError> {
        Scenario::validate(self)
    }
}

/// One test run. Times in s from the start of the run, angles in rad.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, e.g. `mass-double`.
    pub name: String,
    /// One line saying what the test shows.
    pub description: String,
    /// Run length, s.
    pub duration: f64,
    /// Set-point changes, in time order, that the vehicle side feeds its reference filter.
    #[serde(default)]
    pub steps: Vec<SetStep>,
    /// Factor on both masses M_h and M_w (1 = nominal).
    #[serde(default = "one")]
    pub mass_factor: f64,
    /// Factor on J_ε, J_θ, J_ψ; `None` (omitted) = the same as `mass_factor`.
    #[serde(default)]
    pub inertia_factor: Option<f64>,
    /// Disturbances the simulator applies by itself at their times.
    #[serde(default)]
    pub disturbances: Vec<Disturbance>,
}

/// A set-point change at time `t`: from then on the targets are `elevation` and `travel`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetStep {
    /// Time of the change, s.
    pub t: f64,
    /// New elevation target ε*, rad.
    pub elevation: f64,
    /// New travel target ψ*, rad.
    pub travel: f64,
}

/// The axis a disturbance acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// ε (the paper's "roll").
    Elevation,
    /// θ.
    Pitch,
    /// ψ (the paper's "yaw").
    Travel,
}

impl Axis {
    /// Index of the axis in `[f64; 3]` angle arrays and in [`crate::State`] (angles part).
    pub fn index(self) -> usize {
        match self {
            Axis::Elevation => 0,
            Axis::Pitch => 1,
            Axis::Travel => 2,
        }
    }
}

/// A disturbance acting on one axis from time `t`.
///
/// In TOML it is one flat table:
/// `{ t = 2.0, axis = "travel", kind = "acceleration", magnitude = 1.0, duration = 0.5 }`
/// (`duration` only for accelerations; omitted = persistent).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawDisturbance", into = "RawDisturbance")]
pub struct Disturbance {
    /// Start time, s.
    pub t: f64,
    /// Axis acted on.
    pub axis: Axis,
    /// What it does.
    pub kind: DisturbanceKind,
}

/// What a disturbance does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum DisturbanceKind {
    /// Adds `magnitude` rad/s² to the axis' angular acceleration from `t` on, for `duration`
    /// seconds (`None` = persistent step).
    Acceleration {
        /// rad/s².
        magnitude: f64,
        /// s; `None` = for ever.
        duration: Option<f64>,
    },
    /// Makes the angle jump by `magnitude` at `t` (the rate is unchanged).
    Displacement {
        /// rad.
        magnitude: f64,
    },
}

/// The flat TOML form of [`Disturbance`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDisturbance {
    t: f64,
    axis: Axis,
    kind: RawKind,
    magnitude: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    duration: Option<f64>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum RawKind {
    Acceleration,
    Displacement,
}

impl TryFrom<RawDisturbance> for Disturbance {
    type Error = String;
    fn try_from(r: RawDisturbance) -> Result<Self, String> {
        let kind = match (r.kind, r.duration) {
            (RawKind::Acceleration, duration) => DisturbanceKind::Acceleration {
                magnitude: r.magnitude,
                duration,
            },
            (RawKind::Displacement, None) => DisturbanceKind::Displacement {
                magnitude: r.magnitude,
            },
            (RawKind::Displacement, Some(_)) => {
                return Err("`duration` applies only to kind = \"acceleration\"; \
                            a displacement is an instantaneous jump"
                    .into());
            }
        };
        Ok(Disturbance {
            t: r.t,
            axis: r.axis,
            kind,
        })
    }
}

impl From<Disturbance> for RawDisturbance {
    fn from(d: Disturbance) -> Self {
        let (kind, magnitude, duration) = match d.kind {
            DisturbanceKind::Acceleration {
                magnitude,
                duration,
            } => (RawKind::Acceleration, magnitude, duration),
            DisturbanceKind::Displacement { magnitude } => (RawKind::Displacement, magnitude, None),
        };
        RawDisturbance {
            t: d.t,
            axis: d.axis,
            kind,
            magnitude,
            duration,
        }
    }
}

fn one() -> f64 {
    1.0
}

impl Scenario {
    /// A built-in scenario by name (see [`Scenario::builtin_names`]).
    pub fn builtin(name: &str) -> Result<Scenario, SimError> {
        toml_io::builtin(name)
    }

    /// `nominal`, `mass-double`, `mass-half`, `disturbance`.
    pub fn builtin_names() -> &'static [&'static str] {
        BUILTINS.0
    }

    /// The paper's four tests, in the paper's order.
    pub fn paper() -> Vec<Scenario> {
        // The files are compiled in and every one is loaded by the tests, so a failure here is
        // a build defect, not bad input.
        BUILTINS
            .0
            .iter()
            .map(|n| Self::builtin(n).expect("built-in scenario files are valid (tested)"))
            .collect()
    }

    /// Load and validate a scenario from a TOML file (which may `extends` a built-in).
    pub fn load(path: &Path) -> Result<Scenario, SimError> {
        toml_io::load(path)
    }

    /// Parse and validate a scenario from TOML text.
    pub fn from_toml_str(s: &str) -> Result<Scenario, SimError> {
        toml_io::parse(s, "<string>")
    }

    /// A built-in name if it is one, otherwise a path to a TOML file.
    pub fn resolve(name_or_path: &str) -> Result<Scenario, SimError> {
        toml_io::resolve(name_or_path)
    }

    /// The factor applied to the inertias: `inertia_factor`, else `mass_factor`.
    pub fn inertia_scale(&self) -> f64 {
        self.inertia_factor.unwrap_or(self.mass_factor)
    }

    /// The plant of this scenario: `nominal` with masses × `mass_factor` and inertias ×
    /// [`Scenario::inertia_scale`].
    pub fn plant_params(&self, nominal: &HeliParams) -> HeliParams {
        nominal.scaled(self.mass_factor, self.inertia_scale())
    }

    /// Check every value: finite, positive duration and factors, steps in time order within
    /// the run, disturbances with finite magnitudes and positive durations.
    pub fn validate(&self) -> Result<(), SimError> {
        let owner = format!("scenario {}", self.name);
        let o = owner.as_str();
        if self.name.trim().is_empty() {
            return Err(invalid(o, "name", "\"\"", "a non-empty name"));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(invalid(o, "duration", self.duration, "a finite time > 0 s"));
        }
        let time_ok = |t: f64| t.is_finite() && (0.0..=self.duration).contains(&t);
        let within = format!("a time in [0, duration = {}] s", self.duration);
        let mut previous = f64::NEG_INFINITY;
        for (i, s) in self.steps.iter().enumerate() {
            if !time_ok(s.t) {
                return Err(invalid(o, format!("steps[{i}].t"), s.t, within.clone()));
            }
            if s.t <= previous {
                let accepted = format!("later than steps[{}].t = {previous}", i - 1);
                return Err(invalid(o, format!("steps[{i}].t"), s.t, accepted));
            }
            previous = s.t;
            for (field, v) in [("elevation", s.elevation), ("travel", s.travel)] {
                if !v.is_finite() {
                    return Err(invalid(
                        o,
                        format!("steps[{i}].{field}"),
                        v,
                        "a finite angle",
                    ));
                }
            }
        }
        for (field, v) in [
            ("mass_factor", self.mass_factor),
            ("inertia_factor", self.inertia_scale()),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(o, field, v, "a finite factor > 0"));
            }
        }
        for (i, d) in self.disturbances.iter().enumerate() {
            if !time_ok(d.t) {
                return Err(invalid(
                    o,
                    format!("disturbances[{i}].t"),
                    d.t,
                    within.clone(),
                ));
            }
            let (magnitude, duration) = match d.kind {
                DisturbanceKind::Acceleration {
                    magnitude,
                    duration,
                } => (magnitude, duration),
                DisturbanceKind::Displacement { magnitude } => (magnitude, None),
            };
            if !magnitude.is_finite() {
                let f = format!("disturbances[{i}].magnitude");
                return Err(invalid(o, f, magnitude, "a finite value"));
            }
            if let Some(dur) = duration
                && !(dur.is_finite() && dur > 0.0)
            {
                let f = format!("disturbances[{i}].duration");
                return Err(invalid(
                    o,
                    f,
                    dur,
                    "a finite time > 0 s (omit for persistent)",
                ));
            }
        }
        Ok(())
    }
}
