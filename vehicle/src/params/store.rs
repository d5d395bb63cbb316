//! The live parameter values: the [`Gains`] the pilot flies with, the active controller and
//! the vehicle [`Settings`], read and written by table index with every write validated.
//!
//! A gain entry writes its one typed field ([`slot`]: the spec row at the entry's path) in a
//! copy of the gains, which its section's rules and the controllers it can affect then
//! validate; a write that any step refuses changes nothing.

use super::slot::{self, gain_value, set_gain};
use super::table::{Binding, Kind, PARAMS, ParamDef, Setting};
use crate::control::registry::{ControllerKind, Gains};
use heli_protocol::FlightMode;
use std::collections::BTreeMap;

/// Vehicle settings outside the control gains, in SI units (angles in rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Ground-station heartbeat loss time before the failsafe acts, s.
    pub fs_gcs_timeout: f64,
    /// Failsafe action in TRACK (`None`: do nothing).
    pub fs_gcs_action: Option<FlightMode>,
    /// Setpoint envelope on elevation, rad.
    pub elevation_min: f64,
    /// Setpoint envelope on elevation, rad.
    pub elevation_max: f64,
    /// Setpoint envelope on |travel|, rad (unwrapped).
    pub travel_max: f64,
    /// Elevation LAND descends to, rad.
    pub land_elevation: f64,
    /// Distance from `land_elevation` that counts as landed, rad.
    pub land_tolerance: f64,
    /// Stream rates, Hz (0 = off).
    pub rates: StreamRates,
}

/// Default telemetry rates, Hz (0 = off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamRates {
    /// ATTITUDE.
    pub attitude: f64,
    /// ATTITUDE_TARGET.
    pub attitude_target: f64,
    /// ACTUATOR_OUTPUT_STATUS.
    pub actuator: f64,
    /// NAMED_VALUE_FLOAT group and DEBUG_FLOAT_ARRAY.
    pub debug: f64,
    /// SYS_STATUS and SYSTEM_TIME.
    pub sys_status: f64,
}

/// Why a parameter write was refused. Messages are short: they travel in STATUSTEXT.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter has this name.
    #[error("unknown parameter {0}")]
    Unknown(String),
    /// NaN or infinite.
    #[error("{name}: {value} refused, not finite")]
    NonFinite {
        /// Parameter.
        name: String,
        /// Value given.
        value: f64,
    },
    /// Outside [min, max].
    #[error("{name}: {value} refused, range {min}..{max}")]
    OutOfRange {
        /// Parameter.
        name: String,
        /// Value given.
        value: f64,
        /// Smallest accepted.
        min: f64,
        /// Largest accepted.
        max: f64,
    },
    /// Not one of the accepted values.
    #[error("{name}: {value} refused, accepted {accepted}")]
    NotAccepted {
        /// Parameter.
        name: String,
        /// Value given.
        value: f64,
        /// The accepted values.
        accepted: String,
    },
    /// The controllers refused the resulting gains.
    #[error("{name}: {value} refused: {reason}")]
    Invalid {
        /// Parameter.
        name: String,
        /// Value given.
        value: f64,
        /// What the controller said.
        reason: String,
    },
}

/// What a successful write changed, so the caller knows what to push into the pilot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// The value was already in force.
    None,
    /// The gains changed.
    Gains,
    /// The active controller changed.
    Controller,
    /// A vehicle setting changed.
    Setting(Setting),
}

/// The parameter values in force.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamStore {
    gains: Gains,
    /// The gains the store started from: what "reset to defaults" returns to.
    base: Gains,
    /// The active controller's index in [`ControllerKind::ALL`] (CTRL_TYPE's value).
    controller: usize,
    settings: BTreeMap<SettingKey, f64>,
    values: Vec<f64>,
    /// [`ParamStore::settings`] of `settings`, recomputed on every change (read every tick).
    cached: Settings,
}

/// `Setting` as an ordered map key.
type SettingKey = u8;

fn key(s: Setting) -> SettingKey {
    s as u8
}

impl Default for ParamStore {
    fn default() -> Self {
        Self::new(Gains::default())
    }
}

impl ParamStore {
    /// Defaults for everything, with these gains (also the gains a reset returns to).
    pub fn new(gains: Gains) -> Self {
        let mut settings = BTreeMap::new();
        for p in PARAMS.iter() {
            if let (Binding::Setting(s), Some(d)) = (&p.binding, p.default) {
                settings.insert(key(*s), d);
            }
        }
        let mut store = Self {
            base: gains.clone(),
            gains,
            controller: 0,
            cached: settings_of(&settings),
            settings,
            values: Vec::new(),
        };
        store.refresh();
        store
    }

    /// The same store with `kind` the active controller.
    pub fn with_controller(mut self, kind: ControllerKind) -> Self {
        self.controller = kind.index();
        self.refresh();
        self
    }

    /// Every value back to its default (the starting gains, default settings, `it2`).
    pub fn reset(&mut self) {
        *self = Self::new(self.base.clone());
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        PARAMS.len()
    }

    /// Never empty; present for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        PARAMS.is_empty()
    }

    /// The definition at `index`.
    pub fn def(&self, index: usize) -> Option<&'static ParamDef> {
        PARAMS.get(index)
    }

    /// Index of the parameter called `name` (exact match: MAVLink ids are case-sensitive).
    pub fn index_of(&self, name: &str) -> Option<usize> {
        PARAMS.iter().position(|p| p.name == name)
    }

    /// Value at `index`.
    pub fn value(&self, index: usize) -> Option<f64> {
        self.values.get(index).copied()
    }

    /// The gains in force.
    pub fn gains(&self) -> &Gains {
        &self.gains
    }

    /// The active controller.
    pub fn controller(&self) -> ControllerKind {
        ControllerKind::ALL[self.controller]
    }

    /// The vehicle settings in force, in SI units.
    pub fn settings(&self) -> Settings {
        self.cached
    }

    /// Set the parameter at `index` to `value`; on refusal nothing changes.
    pub fn set(&mut self, index: usize, value: f64) -> Result<Change, ParamError> {
        let Some(def) = PARAMS.get(index) else {
            return Err(ParamError::Unknown(format!("#{index}")));
        };
        check_value(def, value)?;
        if self.values[index] == value {
            return Ok(Change::None);
        }
        let change = match &def.binding {
            Binding::Controller => {
                self.controller = value as usize;
                Change::Controller
            }
            Binding::Setting(s) => {
                self.settings.insert(key(*s), value);
                Change::Setting(*s)
            }
            Binding::Gain(path) => {
                let gains =
                    with_gain(&self.gains, path, value).map_err(|reason| ParamError::Invalid {
                        name: def.name.clone(),
                        value,
                        reason,
                    })?;
                self.gains = gains;
                Change::Gains
            }
        };
        self.refresh();
        Ok(change)
    }

    /// Set by name (the tests' shorthand; the protocol and the `--params` file resolve the
    /// name themselves, reporting an unknown one their own way).
    #[cfg(test)]
    pub(crate) fn set_by_name(&mut self, name: &str, value: f64) -> Result<Change, ParamError> {
        let i = self
            .index_of(name)
            .ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        self.set(i, value)
    }

    /// Every value by name, for the `--params` file.
    pub fn to_map(&self) -> BTreeMap<String, f64> {
        PARAMS
            .iter()
            .zip(&self.values)
            .map(|(p, v)| (p.name.clone(), *v))
            .collect()
    }

    /// Apply values by name (a loaded file). Each bad or unknown entry is skipped and
    /// reported; the others apply. Entries apply in table order so that validation sees
    /// the same intermediate states every time.
    pub fn apply_map(&mut self, values: &BTreeMap<String, f64>) -> Vec<String> {
        let mut problems: Vec<String> = values
            .keys()
            .filter(|k| self.index_of(k).is_none())
            .map(|k| format!("unknown parameter {k} ignored"))
            .collect();
        for i in 0..PARAMS.len() {
            if let Some(v) = values.get(&PARAMS[i].name)
                && let Err(e) = self.set(i, *v)
            {
                problems.push(e.to_string());
            }
        }
        problems
    }

    /// Recompute the cached values from gains, controller and settings.
    fn refresh(&mut self) {
        self.cached = settings_of(&self.settings);
        self.values = PARAMS
            .iter()
            .map(|p| match &p.binding {
                Binding::Controller => self.controller as f64,
                Binding::Setting(s) => self.settings.get(&key(*s)).copied().unwrap_or(f64::NAN),
                Binding::Gain(path) => gain_value(&self.gains, path).unwrap_or(f64::NAN),
            })
            .collect();
    }
}

/// The settings in SI units from their parameter values (a missing one reads 0).
fn settings_of(settings: &BTreeMap<SettingKey, f64>) -> Settings {
    let g = |s: Setting| settings.get(&key(s)).copied().unwrap_or(0.0);
    let rad = |s: Setting| g(s).to_radians();
    use Setting::*;
    Settings {
        fs_gcs_timeout: g(FsGcsTimeout),
        fs_gcs_action: match g(FsGcsAction) as u32 {
            0 => None,
            m => FlightMode::from_custom_mode(m),
        },
        elevation_min: rad(EnvElevMin),
        elevation_max: rad(EnvElevMax),
        travel_max: rad(EnvTravelMax),
        land_elevation: rad(LandElevation),
        land_tolerance: rad(LandTolerance),
        rates: StreamRates {
            attitude: g(SrAttitude),
            attitude_target: g(SrAttitudeTarget),
            actuator: g(SrActuator),
            debug: g(SrDebug),
            sys_status: g(SrSysStatus),
        },
    }
}

/// A value's own checks: finite, in range, integral or one of the choices.
fn check_value(def: &ParamDef, value: f64) -> Result<(), ParamError> {
    let name = def.name.clone();
    if !value.is_finite() {
        return Err(ParamError::NonFinite { name, value });
    }
    if value < def.min || value > def.max {
        return Err(ParamError::OutOfRange {
            name,
            value,
            min: def.min,
            max: def.max,
        });
    }
    match def.kind {
        Kind::Real => Ok(()),
        Kind::Integer if value.fract() == 0.0 => Ok(()),
        Kind::Integer => Err(ParamError::NotAccepted {
            name,
            value,
            accepted: format!("whole {}..{}", def.min, def.max),
        }),
        Kind::Choice(c) if c.iter().any(|(v, _)| *v == value) => Ok(()),
        Kind::Choice(c) => Err(ParamError::NotAccepted {
            name,
            value,
            // Values only: the meanings would overflow one STATUSTEXT.
            accepted: c
                .iter()
                .map(|(v, _)| v.to_string())
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

/// `gains` with the number at `path` replaced by `value`, validated by its section's rules
/// and every controller the change can affect ([`slot::validate_change`]).
fn with_gain(gains: &Gains, path: &str, value: f64) -> Result<Gains, String> {
    let mut next = gains.clone();
    set_gain(&mut next, path, value).ok_or_else(|| format!("no gain at {path}"))?;
    slot::validate_change(&next, path)?;
    Ok(next)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_gain_path_resolves_to_a_finite_number() {
        let s = ParamStore::default();
        for (i, p) in PARAMS.iter().enumerate() {
            let v = s.value(i).unwrap();
            assert!(
                v.is_finite(),
                "{} ({:?}) has no value in Gains",
                p.name,
                p.binding
            );
        }
    }

    #[test]
    fn default_and_tuned_gains_are_in_their_ranges() {
        let tuned = |p: &str| Gains::tuned(p).expect("checked-in gains");
        for (what, gains) in [
            ("defaults", Gains::default()),
            ("paper", tuned("paper")),
            ("rig", tuned("rig")),
        ] {
            let s = ParamStore::new(gains);
            for (i, p) in PARAMS.iter().enumerate() {
                let v = s.value(i).unwrap();
                assert!(
                    v >= p.min && v <= p.max,
                    "{what}: {} = {v} outside {}..{}",
                    p.name,
                    p.min,
                    p.max
                );
            }
        }
    }

    #[test]
    fn setting_a_gain_changes_gains_and_only_that_value() {
        let mut s = ParamStore::default();
        let before = s.clone();
        let i = s.index_of("IT2_E_K").unwrap();
        assert_eq!(s.set(i, 30.0), Ok(Change::Gains));
        assert_eq!(s.gains().it2.elevation.k, 30.0);
        for j in 0..s.len() {
            if j != i {
                assert_eq!(s.value(j), before.value(j), "{}", PARAMS[j].name);
            }
        }
        assert_eq!(s.set(i, 30.0), Ok(Change::None));
    }

    #[test]
    fn refused_writes_change_nothing() {
        let mut s = ParamStore::default();
        let before = s.clone();
        let cases: &[(&str, f64)] = &[
            ("IT2_E_K", f64::NAN),
            ("IT2_E_K", f64::INFINITY),
            ("IT2_E_K", 1e9),
            ("IT2_E_K", -1.0),
            ("CTRL_TYPE", 0.5),
            ("CTRL_TYPE", 99.0),
            ("FS_GCS_ACTION", 2.0),
            ("SR_ATTITUDE", -1.0),
        ];
        for &(name, v) in cases {
            let e = s.set_by_name(name, v).expect_err(name);
            assert!(e.to_string().contains(name), "{e}");
            assert!(
                e.to_string().len() <= 50 || matches!(e, ParamError::Invalid { .. }),
                "{e}"
            );
        }
        assert_eq!(s, before);
        assert!(matches!(
            s.set_by_name("NOPE", 1.0),
            Err(ParamError::Unknown(_))
        ));
    }

    #[test]
    fn controller_and_settings() {
        let mut s = ParamStore::default();
        assert_eq!(s.controller(), ControllerKind::It2);
        assert_eq!(s.set_by_name("CTRL_TYPE", 1.0), Ok(Change::Controller));
        assert_eq!(s.controller(), ControllerKind::T1);
        assert_eq!(s.settings().fs_gcs_action, Some(FlightMode::Hold));
        s.set_by_name("FS_GCS_ACTION", 4.0).unwrap();
        assert_eq!(s.settings().fs_gcs_action, Some(FlightMode::Land));
        s.set_by_name("FS_GCS_ACTION", 0.0).unwrap();
        assert_eq!(s.settings().fs_gcs_action, None);
        s.set_by_name("LAND_ELEV", -10.0).unwrap();
        assert!((s.settings().land_elevation - (-10f64).to_radians()).abs() < 1e-12);
        let t = ParamStore::default().with_controller(ControllerKind::Lqr);
        assert_eq!(t.controller(), ControllerKind::Lqr);
        assert_eq!(t.value(0), Some(5.0));
    }

    #[test]
    fn map_round_trip_and_bad_entries_reported() {
        let mut s = ParamStore::default();
        s.set_by_name("REF_WN", 3.0).unwrap();
        s.set_by_name("SR_ATTITUDE", 50.0).unwrap();
        let map = s.to_map();
        let mut t = ParamStore::default();
        assert!(t.apply_map(&map).is_empty());
        assert_eq!(t, s);

        let mut bad = map.clone();
        bad.insert("IT2_E_K".into(), f64::NAN);
        bad.insert("BOGUS".into(), 1.0);
        let mut u = ParamStore::default();
        let problems = u.apply_map(&bad);
        assert_eq!(problems.len(), 2, "{problems:?}");
        assert_eq!(u.gains().it2.elevation.k, Gains::default().it2.elevation.k);
        assert_eq!(u.gains().reference.omega_n, 3.0);
    }
}
