//! Controllers by kind ([`ControllerKind`]), and `Gains`: the one configuration value holding every controller's
//! settings, the autopilot limits, the reference filter and the rate estimator.

use super::adaptive::AdaptiveConfig;
use super::asmc::AsmcConfig;
use super::autopilot::AutopilotConfig;
use super::estimator::EstimatorConfig;
use super::it2::It2Config;
use super::lqr::LqrConfig;
use super::pid::PidConfig;
use super::reference::ReferenceConfig;
use super::spec::{self, Axes, Visit, VisitMut};
use super::{Controller, Tunable};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use super::kind::ControllerKind;

/// Why a controller could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RegistryError {
    /// A configuration value is out of range.
    #[error("invalid {controller} configuration: {message}")]
    Invalid {
        /// Controller name.
        controller: String,
        /// What is wrong.
        message: String,
    },
    /// A gains file could not be read or parsed.
    #[error("gains file {path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// Every tunable setting of the control system, as stored in a gains file (TOML).
///
/// Besides each controller's gains it holds what the controllers share: the decoupling
/// autopilot's limits ([`AutopilotConfig`], capped at the profile's rotors by
/// `eval::run::gains_for_profile`), the reference filter and the rate estimator. They are
/// tuned and validated with the gains, stored in the same file, served as the same PARAM
/// table and applied together ([`Effect::SetGains`](crate::mav::Effect::SetGains)), so they
/// are one value; the name is what the files, docs and users call it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gains {
    /// The paper's adaptive IT2 fuzzy controller.
    pub it2: It2Config,
    /// The type-1 ablation (its footprints are forced to zero when built).
    pub t1: It2Config,
    /// PID: the PD backbone plus integral action.
    pub pid: PidConfig,
    /// [34]-style adaptive computed torque.
    pub adaptive: AdaptiveConfig,
    /// [37]-style adaptive sliding mode.
    pub asmc: AsmcConfig,
    /// Vendor-style LQR with integral states (model-based; an extra reference).
    pub lqr: LqrConfig,
    /// Decoupling autopilot limits (shared by every decoupled controller).
    pub autopilot: AutopilotConfig,
    /// Reference filter.
    pub reference: ReferenceConfig,
    /// Rate estimator (used when the plant measures angles only).
    pub estimator: EstimatorConfig,
}

/// The checked-in gains tuned by `heli-vehicle tune` for each built-in profile
/// (vehicle/gains/<profile>.toml; see docs/evaluation.md for the procedure).
const TUNED: &[(&str, &str)] = &[
    ("paper", include_str!("../../gains/paper.toml")),
    ("rig", include_str!("../../gains/rig.toml")),
];

impl Gains {
    /// The checked-in tuned gains for a built-in profile, or `None` for another profile.
    ///
    /// # Panics
    /// When a checked-in file does not parse, with its path and TOML's line and column: the
    /// files are compiled in, so that is a defect of the build (which
    /// `checked_in_tuned_gains_parse_and_build` keeps from being shipped), never flown on
    /// defaults in its place.
    pub fn tuned(profile: &str) -> Option<Self> {
        let (name, text) = TUNED.iter().find(|(name, _)| *name == profile)?;
        match Self::from_toml_str(text) {
            Ok(g) => Some(g),
            Err(e) => panic!("built-in gains file vehicle/gains/{name}.toml: {e}"),
        }
    }

    /// Parse a gains file's text.
    pub fn from_toml_str(text: &str) -> Result<Self, String> {
        let gains: Self = toml::from_str(text).map_err(|e| e.to_string())?;
        // The shared sections are checked here; each controller's gains when it is built.
        gains.validate_shared()?;
        Ok(gains)
    }

    /// Every row of the shared sections ([`Section::SHARED`]) by its rule, then their
    /// cross-field checks; the message names the field by its dotted path.
    pub fn validate_shared(&self) -> Result<(), String> {
        Section::SHARED.iter().try_for_each(|s| s.validate(self))
    }

    /// Read a gains file.
    pub fn load(path: &Path) -> Result<Self, RegistryError> {
        let err = |message: String| RegistryError::File {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        Self::from_toml_str(&text).map_err(err)
    }

    /// The gains as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            it2: It2Config::default(),
            t1: It2Config::default().type1(),
            pid: PidConfig::default(),
            adaptive: AdaptiveConfig::default(),
            asmc: AsmcConfig::default(),
            lqr: LqrConfig::default(),
            autopilot: AutopilotConfig::default(),
            reference: ReferenceConfig::default(),
            estimator: EstimatorConfig::default(),
        }
    }
}

/// Build the controller `kind` from `gains`.
pub fn build(kind: ControllerKind, gains: &Gains) -> Result<Box<dyn Controller>, RegistryError> {
    let invalid = |message: String| RegistryError::Invalid {
        controller: kind.name().to_string(),
        message,
    };
    let ap = gains.autopilot;
    let checked = |valid: Result<(), String>, build: &dyn Fn() -> Box<dyn Controller>| {
        valid.map(|()| build()).map_err(invalid)
    };
    match kind {
        ControllerKind::It2 => gains.it2.build(kind, ap).map_err(invalid),
        ControllerKind::T1 => gains.t1.type1().build(kind, ap).map_err(invalid),
        ControllerKind::Pid => checked(gains.pid.validate(), &|| gains.pid.build(ap)),
        ControllerKind::Adaptive => {
            checked(gains.adaptive.validate(), &|| gains.adaptive.build(ap))
        }
        ControllerKind::Asmc => checked(gains.asmc.validate(), &|| gains.asmc.build(ap)),
        ControllerKind::Lqr => checked(gains.lqr.validate(), &|| gains.lqr.build(ap)),
    }
}

/// A part of [`Gains`] described by spec rows (control::spec): a controller's gains, or a
/// section every controller shares. Each is one table of a gains file and one run of the
/// PARAM table, in [`Section::all`] order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Section {
    /// The reference generator (`ReferenceConfig::SPEC`, with its hover estimate's).
    Reference,
    /// The decoupling autopilot's limits (`AutopilotConfig::SPEC`).
    Autopilot,
    /// The rate estimator (`EstimatorConfig::SPEC`).
    Estimator,
    /// One controller's gains.
    Controller(ControllerKind),
}

impl Section {
    /// The sections every controller shares (never tuned: none of their rows is searched).
    pub const SHARED: [Self; 3] = [Self::Reference, Self::Autopilot, Self::Estimator];

    /// Every section: the shared ones, then the controllers in [`ControllerKind::ALL`] order
    /// (the order of the PARAM table's gain rows).
    pub fn all() -> impl Iterator<Item = Self> {
        Self::SHARED
            .into_iter()
            .chain(ControllerKind::ALL.map(Self::Controller))
    }

    /// Its table in a gains file, the first part of its dotted paths.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reference => "reference",
            Self::Autopilot => "autopilot",
            Self::Estimator => "estimator",
            Self::Controller(kind) => kind.name(),
        }
    }

    /// The section of a dotted path and the rest of it (`it2.elevation.k`: it2,
    /// `elevation.k`).
    pub fn of_path(path: &str) -> Option<(Self, &str)> {
        let (name, rest) = path.split_once('.')?;
        let section = Self::all().find(|s| s.name() == name)?;
        Some((section, rest))
    }

    /// Every row of this section of `gains` by its rule, then the section's cross-field
    /// checks; the message names the field as `section.axis.field`.
    pub fn validate(self, gains: &Gains) -> Result<(), String> {
        let mut v = spec::Validate::default();
        visit_section(self, gains, &mut v);
        v.result().map_err(|m| format!("{}.{m}", self.name()))
    }
}

/// Each axis (or part) of `section` inside `gains`, with its spec rows (control::spec).
pub fn visit_section(section: Section, gains: &Gains, v: &mut impl Visit) {
    match section {
        Section::Reference => gains.reference.visit(v),
        Section::Autopilot => gains.autopilot.visit(v),
        Section::Estimator => gains.estimator.visit(v),
        Section::Controller(ControllerKind::It2) => gains.it2.visit(v),
        Section::Controller(ControllerKind::T1) => gains.t1.visit(v),
        Section::Controller(ControllerKind::Pid) => gains.pid.visit(v),
        Section::Controller(ControllerKind::Adaptive) => gains.adaptive.visit(v),
        Section::Controller(ControllerKind::Asmc) => gains.asmc.visit(v),
        Section::Controller(ControllerKind::Lqr) => gains.lqr.visit(v),
    }
}

/// [`visit_section`], mutably.
pub fn visit_section_mut(section: Section, gains: &mut Gains, v: &mut impl VisitMut) {
    match section {
        Section::Reference => gains.reference.visit_mut(v),
        Section::Autopilot => gains.autopilot.visit_mut(v),
        Section::Estimator => gains.estimator.visit_mut(v),
        Section::Controller(ControllerKind::It2) => gains.it2.visit_mut(v),
        Section::Controller(ControllerKind::T1) => gains.t1.visit_mut(v),
        Section::Controller(ControllerKind::Pid) => gains.pid.visit_mut(v),
        Section::Controller(ControllerKind::Adaptive) => gains.adaptive.visit_mut(v),
        Section::Controller(ControllerKind::Asmc) => gains.asmc.visit_mut(v),
        Section::Controller(ControllerKind::Lqr) => gains.lqr.visit_mut(v),
    }
}

/// The tunable configuration of `kind` inside `gains`, for the tuner.
pub fn tunable(kind: ControllerKind, gains: &mut Gains) -> &mut dyn Tunable {
    match kind {
        ControllerKind::It2 => &mut gains.it2,
        ControllerKind::T1 => &mut gains.t1,
        ControllerKind::Pid => &mut gains.pid,
        ControllerKind::Adaptive => &mut gains.adaptive,
        ControllerKind::Asmc => &mut gains.asmc,
        ControllerKind::Lqr => &mut gains.lqr,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_controller_builds_with_default_gains() {
        let g = Gains::default();
        for kind in ControllerKind::ALL {
            assert!(build(kind, &g).is_ok(), "{kind}");
        }
    }

    #[test]
    fn checked_in_tuned_gains_parse_and_build() {
        for (profile, text) in TUNED {
            let g = Gains::from_toml_str(text).unwrap_or_else(|e| panic!("{profile}: {e}"));
            for kind in ControllerKind::ALL {
                build(kind, &g).unwrap_or_else(|e| panic!("{profile}/{kind}: {e}"));
            }
        }
        assert!(Gains::tuned("nope").is_none());
    }

    #[test]
    fn every_controller_counts_its_weights_per_axis() {
        // The checked-in gains: it2 and t1 with the gravity weight on elevation only.
        for profile in ["paper", "rig"] {
            let g = Gains::tuned(profile).expect("a built-in profile");
            for kind in ControllerKind::ALL {
                let c = build(kind, &g).expect("builds");
                let axes = c.weight_axes();
                assert_eq!(
                    axes.iter().sum::<usize>(),
                    c.weights().len(),
                    "{profile}/{kind}"
                );
                if matches!(kind, ControllerKind::It2 | ControllerKind::T1) {
                    assert_eq!(axes, [26, 25, 25], "{profile}/{kind}");
                }
            }
        }
        let plain = build(ControllerKind::It2, &Gains::default()).expect("builds");
        assert_eq!(plain.weight_axes(), [25, 25, 25], "no gravity term");
    }

    #[test]
    fn gains_files_hold_no_plant_limits() {
        // The rotor limits are the profile's (eval::run::gains_for_profile), never a gain.
        let e = Gains::from_toml_str("[autopilot]\nrotor_max = 2.85\n").unwrap_err();
        assert!(e.contains("rotor_max") && e.contains("line 2"), "{e}");
        assert!(!Gains::default().to_toml().contains("rotor_"));
    }

    #[test]
    fn a_gains_file_pitch_limit_of_a_right_angle_or_more_is_refused() {
        // Beyond π/1.4 the flight limits' tan(0.7 · limit) < 0 made the travel
        // acceleration limit negative; the PARAM row's range (0.01-1.5) is inside.
        for bad in [std::f64::consts::FRAC_PI_2, 2.5] {
            let e =
                Gains::from_toml_str(&format!("[autopilot]\npitch_limit = {bad}\n")).unwrap_err();
            assert!(
                e.contains("autopilot.pitch_limit") && e.contains("pi/2"),
                "{e}"
            );
        }
        let g = Gains::from_toml_str("[autopilot]\npitch_limit = 1.5\n").unwrap();
        let l = super::super::reference::FlightLimits::derive(
            &heli_sim::HeliParams::default(),
            &g.autopilot,
            0.0,
        );
        assert!(l.travel_acc > 0.0 && l.travel_jerk > 0.0, "{l:?}");
    }

    #[test]
    fn the_lqr_design_model_is_written_only_when_it_is_not_table_1() {
        assert!(!Gains::default().to_toml().contains("lqr.model"));
        let mut g = Gains::default();
        g.lqr.model.m_h *= 1.1;
        let text = g.to_toml();
        assert!(text.contains("[lqr.model]"), "{text}");
        assert_eq!(Gains::from_toml_str(&text).unwrap(), g);
    }

    #[test]
    fn free_gains_of_the_wrong_length_are_refused_and_change_nothing() {
        for name in ControllerKind::ALL {
            let mut g = Gains::default();
            let before = g.clone();
            let t = tunable(name, &mut g);
            let values: Vec<f64> = t.free_gains().iter().map(|f| f.value).collect();
            let e = t.try_set_free_gains(&values[1..]).unwrap_err();
            assert_eq!(
                (e.expected, e.got),
                (values.len(), values.len() - 1),
                "{name}"
            );
            assert_eq!(g, before, "{name}");
            tunable(name, &mut g).try_set_free_gains(&values).unwrap();
        }
    }

    /// A controller's configuration survives a gains file, a missing table takes its
    /// defaults, an unknown field is refused, and so is `partial`, an axis table with some
    /// fields only (each axis has its own defaults: none are taken from another axis).
    fn round_trips<C>(partial: Option<&str>)
    where
        C: Default + PartialEq + std::fmt::Debug + Serialize + serde::de::DeserializeOwned,
    {
        let cfg = C::default();
        let text = toml::to_string(&cfg).unwrap();
        assert_eq!(toml::from_str::<C>(&text).unwrap(), cfg);
        assert_eq!(toml::from_str::<C>("").unwrap(), cfg);
        assert!(toml::from_str::<C>("bogus = 1.0\n").is_err());
        if let Some(p) = partial {
            assert!(toml::from_str::<C>(p).is_err(), "{p}");
        }
    }

    #[test]
    fn every_controller_configuration_round_trips_through_toml() {
        round_trips::<It2Config>(Some("[pitch]\nk = 3.0\n"));
        round_trips::<PidConfig>(Some("[travel]\nk = 3.0\n"));
        round_trips::<AdaptiveConfig>(Some("[pitch]\nk = 3.0\n"));
        round_trips::<AsmcConfig>(Some("[pitch]\nk = 3.0\n"));
        round_trips::<LqrConfig>(None);
        // lqr's fields are not per axis: a partial table keeps the other defaults.
        let partial: LqrConfig = toml::from_str("r = [0.04, 0.2]\n").unwrap();
        assert_eq!(partial.r[1], 0.2);
    }

    #[test]
    fn gains_round_trip_through_toml() {
        let g = Gains::default();
        assert_eq!(Gains::from_toml_str(&g.to_toml()).unwrap(), g);
        assert!(Gains::from_toml_str("[it2.elevation]\nk = \"x\"").is_err());
        assert!(Gains::from_toml_str("[bogus]\n").is_err());
    }
}
