//! The component-metadata files generated from the parameter table: `general.json` and the
//! parameter metadata that QGroundControl and heli-gcs download over MAVLink FTP
//! (schema in [`heli_protocol::metadata`]), with their FTP paths and `mftp://` URIs.
//!
//! They describe the parameter set at boot (the component-information protocol treats
//! metadata as static from boot): defaults are those of the store the vehicle started with
//! (the tuned gains of the profile flown), as in docs/parameters.md.

use super::store::ParamStore;
use super::table::{Binding, Kind, PARAMS};
use heli_protocol::ftp::crc32;
use heli_protocol::metadata::{
    GeneralMetadata, MFTP_SCHEME, MetadataFile, ParamMetadata, ParameterMetadata, SCHEMA_VERSION,
    TYPE_PARAMETER, ValueMeaning,
};

/// FTP path of the general metadata file.
pub const GENERAL_PATH: &str = "metadata/general.json";
/// FTP path of the parameter metadata file.
pub const PARAMETERS_PATH: &str = "metadata/parameters.json";

/// The `mftp://` URI of a served path.
pub fn uri(path: &str) -> String {
    format!("{MFTP_SCHEME}{path}")
}

/// The parameter metadata of every parameter, in index order, with the defaults of `store`.
pub fn parameter_metadata(store: &ParamStore) -> ParameterMetadata {
    let mut defaults = store.clone();
    defaults.reset();
    let parameters = PARAMS
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (decimal_places, increment, values) = match p.kind {
                Kind::Real => (None, None, Vec::new()),
                Kind::Integer => (Some(0), Some(1.0), Vec::new()),
                Kind::Choice(c) => (
                    Some(0),
                    None,
                    c.iter()
                        .map(|(v, d)| ValueMeaning {
                            value: *v,
                            description: d.to_string(),
                        })
                        .collect(),
                ),
            };
            let long_desc = match &p.binding {
                Binding::Gain(path) => format!(
                    "Control gain `{path}`; the default is the tuned value of the profile \
                     flown (vehicle/gains/<profile>.toml)."
                ),
                Binding::Controller => "Selects the active controller.".to_string(),
                Binding::Setting(_) => String::new(),
            };
            ParamMetadata {
                name: p.name.clone(),
                kind: "Float".to_string(),
                short_desc: p.description.clone(),
                long_desc,
                units: p.unit.to_string(),
                default: defaults.value(i),
                min: Some(p.min),
                max: Some(p.max),
                decimal_places,
                increment,
                values,
                group: p.name.split('_').next().unwrap_or_default().to_string(),
            }
        })
        .collect();
    let uid = crc32(0, &serde_json::to_vec(&parameters).unwrap_or_default());
    ParameterMetadata {
        version: SCHEMA_VERSION,
        uid,
        scope: "Firmware".into(),
        parameters,
    }
}

/// The files served: (general.json, parameter metadata JSON), both from `store`.
pub fn files(store: &ParamStore) -> (Vec<u8>, Vec<u8>) {
    // Compact JSON: it travels in 239-byte FTP chunks. Serializing these plain structs
    // cannot fail; an empty file would still be served
    // (and rejected by any reader) rather than panicking the vehicle.
    let params = serde_json::to_vec(&parameter_metadata(store)).unwrap_or_default();
    let general = GeneralMetadata {
        version: SCHEMA_VERSION,
        vendor_name: "heli".into(),
        model_name: "3-DOF lab helicopter (adaptive IT2 fuzzy autopilot)".into(),
        firmware_version: env!("CARGO_PKG_VERSION").into(),
        hardware_version: String::new(),
        metadata_types: vec![MetadataFile {
            kind: TYPE_PARAMETER,
            uri: uri(PARAMETERS_PATH),
            file_crc: Some(crc32(0, &params)),
        }],
    };
    let general = serde_json::to_vec(&general).unwrap_or_default();
    (general, params)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_described_with_its_range() {
        let store = ParamStore::default();
        let m = parameter_metadata(&store);
        assert_eq!(m.parameters.len(), PARAMS.len());
        for (i, (p, def)) in m.parameters.iter().zip(PARAMS.iter()).enumerate() {
            assert_eq!(p.name, def.name);
            assert_eq!((p.min, p.max), (Some(def.min), Some(def.max)));
            let d = p.default.expect("default");
            assert!(
                p.accepts(d),
                "{}: default {d} outside its own range",
                p.name
            );
            assert_eq!(Some(d), store.value(i));
        }
        let fs = m
            .parameters
            .iter()
            .find(|p| p.name == "FS_GCS_ACTION")
            .expect("exists");
        assert_eq!(fs.values.len(), 3);
        let ctrl = &m.parameters[0];
        assert!(ctrl.whole() && !ctrl.accepts(0.5));
    }

    #[test]
    fn general_file_points_at_the_parameter_file_with_its_crc() {
        let (general, params) = files(&ParamStore::default());
        let g: GeneralMetadata = serde_json::from_slice(&general).expect("parses");
        assert_eq!(g.metadata_types.len(), 1);
        assert_eq!(g.metadata_types[0].file_crc, Some(crc32(0, &params)));
        let path = g
            .parameter_uri()
            .and_then(heli_protocol::metadata::mftp_path);
        assert_eq!(path, Some(PARAMETERS_PATH));
        let p: ParameterMetadata = serde_json::from_slice(&params).expect("parses");
        assert_eq!(p.version, SCHEMA_VERSION);
        assert_eq!(p.scope, "Firmware");
        // Required by the schemas: parameter `uid` and `scope`; general `fileCrc`, and no
        // empty `hardwareVersion` (its pattern refuses one).
        let raw: serde_json::Value = serde_json::from_slice(&params).expect("json");
        assert!(raw.get("uid").is_some_and(serde_json::Value::is_u64));
        let raw: serde_json::Value = serde_json::from_slice(&general).expect("json");
        assert!(raw.get("hardwareVersion").is_none());
        assert!(
            raw["firmwareVersion"]
                .as_str()
                .is_some_and(|v| v.split('.').count() == 3)
        );
    }
}
