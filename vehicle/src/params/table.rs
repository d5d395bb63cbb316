//! THE parameter table: every value a ground station can read and set, with its unit, range,
//! default and meaning, and where it lands (a field of [`Gains`] or a vehicle [`Setting`]).
//!
//! This one table feeds the MAVLink parameter protocol, the `--params` file and
//! `docs/parameters.md`. The gain rows are not written here: they come from the spec rows of
//! each section of the gains ([`crate::control::spec`]: PARAM name suffix, range, unit, doc;
//! the shared sections REF, AP, EST, then each controller's), which also give the validation
//! and the tuner's ranges. Only the controller choice and the vehicle settings are rows here.
//!
//! Its order is the PARAM_VALUE index order and never depends on runtime state, so the set a
//! ground station synced stays the same for the whole run. Across versions a parameter is its
//! name, not its index (docs/protocol.md, Parameters): a new parameter goes where its section
//! lists it (a new gain row with its controller), even though that shifts the later indices;
//! a name is never renamed, reused or removed unannounced. `names.txt` lists every name in
//! order, and a test fails until a change updates it deliberately.
//!
//! [`Gains`]: crate::control::registry::Gains

use crate::control::registry::{ControllerKind, Gains, Section, visit_section};
use crate::control::spec::{Axis, Spec, Visit};
use std::sync::LazyLock;

/// Where a parameter's value lives.
#[derive(Debug, Clone, PartialEq)]
pub enum Binding {
    /// A number inside `Gains`, by dotted path (`it2.elevation.k`, `estimator.bandwidth.0`).
    /// Its default is the checked-in tuned value in `Gains::default()`.
    Gain(String),
    /// The active controller: an index into [`ControllerKind::ALL`].
    Controller,
    /// A vehicle setting outside the control gains.
    Setting(Setting),
}

/// Vehicle settings that are not control gains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Setting {
    /// Seconds without a ground-station HEARTBEAT before the failsafe acts.
    FsGcsTimeout,
    /// What the failsafe does in TRACK: 0 nothing, 1 HOLD, 4 LAND.
    FsGcsAction,
    /// Lowest elevation a setpoint or mission item may ask for, deg.
    EnvElevMin,
    /// Highest elevation a setpoint or mission item may ask for, deg.
    EnvElevMax,
    /// Largest |travel| a setpoint or mission item may ask for, deg (unwrapped).
    EnvTravelMax,
    /// Elevation LAND descends to before disarming, deg.
    LandElevation,
    /// How close to the landing elevation counts as landed, deg.
    LandTolerance,
    /// ATTITUDE rate, Hz.
    SrAttitude,
    /// ATTITUDE_TARGET rate, Hz.
    SrAttitudeTarget,
    /// ACTUATOR_OUTPUT_STATUS (rotor forces) rate, Hz.
    SrActuator,
    /// NAMED_VALUE_FLOAT group and DEBUG_FLOAT_ARRAY (weights) rate, Hz.
    SrDebug,
    /// SYS_STATUS and SYSTEM_TIME rate, Hz.
    SrSysStatus,
}

/// What values a parameter takes.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// Any real number in [min, max].
    Real,
    /// A whole number in [min, max].
    Integer,
    /// One of the listed values (value, meaning).
    Choice(&'static [(f64, &'static str)]),
}

/// One parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDef {
    /// MAVLink id, at most 16 ASCII characters.
    pub name: String,
    /// Unit as shown to users ("" when dimensionless).
    pub unit: &'static str,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Default for settings and the controller; `None` for gains (from `Gains::default()`).
    pub default: Option<f64>,
    /// Values accepted.
    pub kind: Kind,
    /// One line saying what it does.
    pub description: String,
    /// Where the value lives.
    pub binding: Binding,
}

/// Failsafe actions: what FS_GCS_ACTION accepts (values are the FlightMode numbers).
pub const FS_ACTIONS: &[(f64, &str)] = &[(0.0, "none"), (1.0, "HOLD"), (4.0, "LAND")];

/// The table, built once.
pub static PARAMS: LazyLock<Vec<ParamDef>> = LazyLock::new(build);

/// The PARAM rows of a section of the gains: one per spec row with a PARAM (control::spec),
/// in row order axis after axis, named `PREFIX_AXIS_SUFFIX` (`PREFIX_SUFFIX` without axes),
/// bound to `section.axis.field`, described as `what, axis: doc` (a shared section, without
/// `what`: the row's doc alone).
struct GainParams<'a> {
    out: &'a mut Vec<ParamDef>,
    section: Section,
}

impl Visit for GainParams<'_> {
    fn axis<A>(&mut self, axis: Axis, _: &A, spec: &Spec<A>) {
        // The type-1 ablation's footprint is always 0 (It2Config::type1): no T1 FOU.
        let skip = if self.section == Section::Controller(ControllerKind::T1) {
            "fou"
        } else {
            ""
        };
        let (prefix, what) = naming(self.section);
        for r in spec.rows.iter().filter(|r| r.field != skip) {
            let Some(p) = r.param else { continue };
            let name = if axis.letter.is_empty() {
                format!("{prefix}_{}", p.suffix)
            } else {
                format!("{prefix}_{}_{}", axis.letter, p.suffix)
            };
            let description = match (what, axis.name) {
                ("", _) => r.doc.to_string(),
                (what, "") => format!("{what}: {}", r.doc),
                (what, axis) => format!("{what}, {axis}: {}", r.doc),
            };
            let path = format!("{}.{}", self.section.name(), axis.path(r.field));
            self.out
                .push(gain(&name, &path, r.unit, p.min, p.max, &description));
        }
    }
}

/// A section's PARAM name prefix and the words its descriptions start with ("" for a shared
/// section, whose rows' docs say it all).
fn naming(section: Section) -> (&'static str, &'static str) {
    match section {
        Section::Reference => ("REF", ""),
        Section::Autopilot => ("AP", ""),
        Section::Estimator => ("EST", ""),
        Section::Controller(kind) => match kind {
            ControllerKind::It2 => ("IT2", "it2"),
            ControllerKind::T1 => ("T1", "t1 (type-1 ablation)"),
            ControllerKind::Pid => ("PID", "pid"),
            ControllerKind::Adaptive => ("ADP", "adaptive"),
            ControllerKind::Asmc => ("ASMC", "asmc"),
            ControllerKind::Lqr => ("LQR", "lqr"),
        },
    }
}

fn gain(name: &str, path: &str, unit: &'static str, min: f64, max: f64, desc: &str) -> ParamDef {
    ParamDef {
        name: name.to_string(),
        unit,
        min,
        max,
        default: None,
        kind: Kind::Real,
        description: desc.to_string(),
        binding: Binding::Gain(path.to_string()),
    }
}

fn setting(
    name: &str,
    s: Setting,
    unit: &'static str,
    (min, max): (f64, f64),
    default: f64,
    kind: Kind,
    desc: &str,
) -> ParamDef {
    ParamDef {
        name: name.to_string(),
        unit,
        min,
        max,
        default: Some(default),
        kind,
        description: desc.to_string(),
        binding: Binding::Setting(s),
    }
}

fn build() -> Vec<ParamDef> {
    let controllers = ControllerKind::ALL
        .iter()
        .enumerate()
        .map(|(i, n)| format!("{i} {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    let mut t = vec![ParamDef {
        name: "CTRL_TYPE".into(),
        unit: "",
        min: 0.0,
        max: (ControllerKind::ALL.len() - 1) as f64,
        default: Some(0.0),
        kind: Kind::Integer,
        description: format!("active controller, switched live and bumplessly: {controllers}"),
        binding: Binding::Controller,
    }];
    let defaults = Gains::default();
    for section in Section::all() {
        let mut v = GainParams {
            out: &mut t,
            section,
        };
        visit_section(section, &defaults, &mut v);
    }
    use Setting::*;
    let hz = (0.0, 100.0);
    t.extend([
        setting("FS_GCS_TIMEOUT", FsGcsTimeout, "s", (0.5, 600.0), 5.0, Kind::Real,
            "ground-station heartbeat loss time before the failsafe acts (vehicle clock)"),
        setting("FS_GCS_ACTION", FsGcsAction, "", (0.0, 4.0), 1.0, Kind::Choice(FS_ACTIONS),
            "failsafe action in TRACK on heartbeat loss: 0 none, 1 HOLD, 4 LAND"),
        setting("ENV_ELEV_MIN", EnvElevMin, "deg", (-90.0, 0.0), -27.0, Kind::Real,
            "lowest elevation a setpoint or mission item may ask for"),
        setting("ENV_ELEV_MAX", EnvElevMax, "deg", (0.0, 90.0), 35.0, Kind::Real,
            "highest elevation a setpoint or mission item may ask for"),
        setting("ENV_TRAV_MAX", EnvTravelMax, "deg", (0.0, 360000.0), 36000.0, Kind::Real,
            "largest |travel| (unwrapped) a setpoint or mission item may ask for"),
        setting("LAND_ELEV", LandElevation, "deg", (-90.0, 30.0), -26.0, Kind::Real,
            "elevation LAND descends to before disarming"),
        setting("LAND_TOL", LandTolerance, "deg", (0.1, 20.0), 1.0, Kind::Real,
            "distance from LAND_ELEV that counts as landed"),
        setting("SR_ATTITUDE", SrAttitude, "Hz", hz, 20.0, Kind::Real, "ATTITUDE stream rate (0 = off)"),
        setting("SR_ATT_TARGET", SrAttitudeTarget, "Hz", hz, 10.0, Kind::Real,
            "ATTITUDE_TARGET stream rate (0 = off)"),
        setting("SR_ACTUATOR", SrActuator, "Hz", hz, 10.0, Kind::Real,
            "ACTUATOR_OUTPUT_STATUS (rotor forces) stream rate (0 = off)"),
        setting("SR_DEBUG", SrDebug, "Hz", hz, 10.0, Kind::Real,
            "NAMED_VALUE_FLOAT (errors, indices, unwrapped travel) and DEBUG_FLOAT_ARRAY (weights) rate"),
        setting("SR_SYS_STATUS", SrSysStatus, "Hz", hz, 1.0, Kind::Real,
            "SYS_STATUS and SYSTEM_TIME stream rate (0 = off)"),
    ]);
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn names_are_unique_ascii_and_fit_mavlink() {
        let mut seen = HashSet::new();
        for p in PARAMS.iter() {
            assert!(
                !p.name.is_empty() && p.name.len() <= 16,
                "{} too long",
                p.name
            );
            assert!(
                p.name
                    .bytes()
                    .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit() || b == b'_')
            );
            assert!(seen.insert(p.name.clone()), "duplicate {}", p.name);
            assert!(p.min <= p.max, "{}", p.name);
        }
    }

    #[test]
    fn parameter_names_change_only_deliberately() {
        let listed: Vec<&str> = include_str!("names.txt")
            .lines()
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .collect();
        let names: Vec<&str> = PARAMS.iter().map(|p| p.name.as_str()).collect();
        let gone: Vec<_> = listed.iter().filter(|n| !names.contains(n)).collect();
        assert!(
            gone.is_empty(),
            "parameters renamed or removed: {gone:?}. A --params file or a ground station's \
             saved parameters naming them lose their values: keep the names, or announce the \
             change in docs/protocol.md and then remove them from params/names.txt"
        );
        let new: Vec<_> = names.iter().filter(|n| !listed.contains(n)).collect();
        assert!(
            new.is_empty(),
            "new parameters {new:?}: add them to params/names.txt where the table lists them"
        );
        assert_eq!(names, listed, "params/names.txt is the table's order");
    }

    #[test]
    fn settings_defaults_are_in_range() {
        for p in PARAMS.iter() {
            if let Some(d) = p.default {
                assert!(
                    d >= p.min && d <= p.max,
                    "{} default {d} outside range",
                    p.name
                );
                if let Kind::Choice(c) = p.kind {
                    assert!(c.iter().any(|(v, _)| *v == d));
                }
            }
        }
    }
}
