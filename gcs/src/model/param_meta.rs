//! What the ground station knows about a vehicle's parameters beyond their values: unit,
//! accepted range, default and meaning.
//!
//! PARAM_VALUE carries only a name and a number. The rest comes from the vehicle itself: its
//! component metadata, downloaded over MAVLink FTP by [`super::metadata_tx`] in the schema
//! the vehicle writes ([`heli_protocol::metadata`]), so the ground station never ships a copy
//! that could drift from the vehicle it talks to. A vehicle that serves none is shown with
//! values only, and the reason said. The vehicle still has the last word: a set outside the
//! range is refused by the vehicle and the refusal shown.

use std::collections::BTreeMap;

use heli_protocol::metadata::{ParamMetadata, ParameterMetadata};

/// One parameter's metadata (the shared schema).
pub type ParamMeta = ParamMetadata;

/// A vehicle's parameter metadata, as far as the ground station got.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum MetaState {
    /// Not asked for yet.
    #[default]
    NotAsked,
    /// Download running.
    Fetching,
    /// Downloaded, by name.
    Loaded(BTreeMap<String, ParamMeta>),
    /// The vehicle serves none, or the download failed: why.
    Unavailable(String),
}

impl MetaState {
    /// From the downloaded file.
    pub fn loaded(file: ParameterMetadata) -> MetaState {
        MetaState::Loaded(
            file.parameters
                .into_iter()
                .map(|p| (p.name.clone(), p))
                .collect(),
        )
    }

    /// The metadata of `name`, if known.
    pub fn get(&self, name: &str) -> Option<&ParamMeta> {
        match self {
            MetaState::Loaded(m) => m.get(name),
            _ => None,
        }
    }

    /// (unit, accepted range) for a table row; empty when unknown.
    pub fn columns(&self, name: &str) -> (String, String) {
        self.get(name).map_or((String::new(), String::new()), |m| {
            (m.units.clone(), m.range_text())
        })
    }

    /// A line for the user when there is no metadata to show, `None` once loaded.
    pub fn note(&self) -> Option<String> {
        match self {
            MetaState::Loaded(_) => None,
            MetaState::NotAsked => Some("parameter metadata not requested".into()),
            MetaState::Fetching => Some("downloading parameter metadata from the vehicle".into()),
            MetaState::Unavailable(why) => Some(format!(
                "no parameter metadata from the vehicle (units, ranges and descriptions \
                 not shown): {why}"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> ParameterMetadata {
        serde_json::from_str(
            r#"{"version":1,"parameters":[
              {"name":"FS_GCS_ACTION","type":"Float","shortDesc":"what the failsafe does",
               "min":0,"max":4,"decimalPlaces":0,
               "values":[{"value":0,"description":"none"},{"value":4,"description":"LAND"}]},
              {"name":"REF_WN","type":"Float","shortDesc":"omega_n","units":"rad/s",
               "min":0.1,"max":50,"default":4}]}"#,
        )
        .expect("parses")
    }

    #[test]
    fn loaded_metadata_gives_units_ranges_and_checks() {
        let m = MetaState::loaded(file());
        assert_eq!(m.note(), None);
        assert_eq!(
            m.columns("REF_WN"),
            ("rad/s".to_string(), "0.1 .. 50".to_string())
        );
        let fs = m.get("FS_GCS_ACTION").expect("known");
        assert!(fs.accepts(4.0) && !fs.accepts(2.0));
        assert_eq!(m.columns("NOPE"), (String::new(), String::new()));
    }

    #[test]
    fn missing_metadata_is_said_not_invented() {
        let m = MetaState::Unavailable("vehicle 1 refused: DENIED".into());
        assert_eq!(m.get("REF_WN"), None);
        assert_eq!(m.columns("REF_WN"), (String::new(), String::new()));
        assert!(m.note().is_some_and(|n| n.contains("DENIED")));
    }
}
