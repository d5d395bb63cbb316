//! Component metadata files (MAVLink component-information protocol), the schema both
//! sides share: the vehicle generates them from its parameter table and serves them over
//! MAVLink FTP; ground stations (heli-gcs, QGroundControl) download and read them.
//!
//! - [`GeneralMetadata`]: `general.json` (COMP_METADATA_TYPE_GENERAL), whose URI and CRC
//!   COMPONENT_METADATA (397) / COMPONENT_INFORMATION (395) carry; it lists the other files.
//! - [`ParameterMetadata`]: the parameter file (COMP_METADATA_TYPE_PARAMETER) in the layout
//!   of mavlink/component_information/parameter.schema.json, which QGroundControl reads:
//!   `name`, `type`, `shortDesc`, `longDesc`, `units`, `default`, `min`, `max`,
//!   `decimalPlaces`, `increment`, `values` (enums).
//!
//! Field names and required fields follow mavlink/component_information/
//! {general,parameter}.schema.json (`parameter`: `version`, `uid`, `scope`, `parameters`;
//! `general`: `version`, `metadataTypes` with `type`, `uri`, `fileCrc`).
//!
//! Every parameter of this vehicle travels as MAV_PARAM_TYPE_REAL32, so `type` is always
//! `"Float"`; a whole-number parameter says so with `decimalPlaces: 0` and `increment: 1`
//! ([`ParamMetadata::whole`]).

use serde::{Deserialize, Serialize};

/// Schema version written in both files.
pub const SCHEMA_VERSION: u32 = 1;
/// COMP_METADATA_TYPE_PARAMETER.
pub const TYPE_PARAMETER: u8 = 1;
/// URI scheme of files served over MAVLink FTP.
pub const MFTP_SCHEME: &str = "mftp://";

/// `general.json`: who the component is and where its other metadata lives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct GeneralMetadata {
    /// Schema version.
    pub version: u32,
    /// Vendor.
    #[serde(default)]
    pub vendor_name: String,
    /// Model.
    #[serde(default)]
    pub model_name: String,
    /// Firmware version text.
    #[serde(default)]
    pub firmware_version: String,
    /// Hardware version text (`major.minor.patch`; left out when empty, as the schema's
    /// pattern does not admit an empty string).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub hardware_version: String,
    /// The other metadata files.
    #[serde(default)]
    pub metadata_types: Vec<MetadataFile>,
}

/// One entry of `metadataTypes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct MetadataFile {
    /// COMP_METADATA_TYPE.
    #[serde(rename = "type")]
    pub kind: u8,
    /// Where it is (`mftp://…` on the vehicle, or http(s)).
    pub uri: String,
    /// [`crate::ftp::crc32`] of the file (for caching).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file_crc: Option<u32>,
}

impl GeneralMetadata {
    /// The URI of the parameter metadata, if listed.
    pub fn parameter_uri(&self) -> Option<&str> {
        self.metadata_types
            .iter()
            .find(|m| m.kind == TYPE_PARAMETER)
            .map(|m| m.uri.as_str())
    }
}

/// The parameter metadata file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterMetadata {
    /// Schema version.
    pub version: u32,
    /// Identifies this metadata (required by the schema; ours is a CRC of the parameter
    /// entries, so it changes exactly when they do).
    #[serde(default)]
    pub uid: u32,
    /// What it applies to (`"Firmware"`: any vehicle running this firmware).
    #[serde(default)]
    pub scope: String,
    /// Every parameter, in PARAM_VALUE index order.
    pub parameters: Vec<ParamMetadata>,
}

/// One enum value of a parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValueMeaning {
    /// The value.
    pub value: f64,
    /// What it means.
    pub description: String,
}

/// One parameter's metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ParamMetadata {
    /// MAVLink id.
    pub name: String,
    /// Value type as the schema names it (`"Float"` for all of ours).
    #[serde(rename = "type")]
    pub kind: String,
    /// One line.
    pub short_desc: String,
    /// More text, when there is any.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub long_desc: String,
    /// Unit ("" when dimensionless).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub units: String,
    /// Default value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub default: Option<f64>,
    /// Smallest accepted value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Largest accepted value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Digits a ground station shows; 0 for whole numbers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decimal_places: Option<u8>,
    /// Step of the value (1 for whole numbers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub increment: Option<f64>,
    /// The only accepted values, when the parameter is an enum.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub values: Vec<ValueMeaning>,
    /// Group a ground station files it under.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub group: String,
}

impl ParamMetadata {
    /// Whether only whole numbers are accepted.
    pub fn whole(&self) -> bool {
        self.decimal_places == Some(0)
    }

    /// Whether `v` is accepted (as far as the metadata says: the vehicle has the last word).
    pub fn accepts(&self, v: f64) -> bool {
        if !v.is_finite() {
            return false;
        }
        if !self.values.is_empty() {
            return self.values.iter().any(|x| x.value == v);
        }
        self.min.is_none_or(|lo| v >= lo)
            && self.max.is_none_or(|hi| v <= hi)
            && (!self.whole() || v.fract() == 0.0)
    }

    /// The accepted values as text: `0 none, 1 HOLD`, `0 .. 5 (whole)`, `0.1 .. 50`.
    pub fn range_text(&self) -> String {
        if !self.values.is_empty() {
            let parts: Vec<String> = self
                .values
                .iter()
                .map(|v| format!("{} {}", v.value, v.description))
                .collect();
            return parts.join(", ");
        }
        let bound = |b: Option<f64>| b.map_or_else(|| "?".to_string(), |x| x.to_string());
        let whole = if self.whole() { " (whole)" } else { "" };
        format!("{} .. {}{whole}", bound(self.min), bound(self.max))
    }
}

/// The FTP path of an `mftp://` URI (`mftp://[;comp=N]path` → `path`), `None` for other
/// schemes.
pub fn mftp_path(uri: &str) -> Option<&str> {
    let rest = uri.strip_prefix(MFTP_SCHEME)?;
    let rest = match rest.strip_prefix("[;comp=") {
        Some(r) => r.split_once(']')?.1,
        None => rest,
    };
    Some(rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn real(min: f64, max: f64) -> ParamMetadata {
        ParamMetadata {
            name: "X".into(),
            kind: "Float".into(),
            short_desc: "x".into(),
            long_desc: String::new(),
            units: "rad".into(),
            default: Some(1.0),
            min: Some(min),
            max: Some(max),
            decimal_places: None,
            increment: None,
            values: vec![],
            group: String::new(),
        }
    }

    #[test]
    fn parameter_json_uses_the_schema_names() {
        let mut p = real(0.0, 5.0);
        p.decimal_places = Some(0);
        let j = serde_json::to_value(&p).expect("serializes");
        for key in [
            "name",
            "type",
            "shortDesc",
            "units",
            "default",
            "min",
            "max",
        ] {
            assert!(j.get(key).is_some(), "{key} missing in {j}");
        }
        assert_eq!(j["decimalPlaces"], 0);
        assert!(j.get("longDesc").is_none() && j.get("values").is_none());
        let back: ParamMetadata = serde_json::from_value(j).expect("parses");
        assert_eq!(back, p);
    }

    #[test]
    fn ranges_check_and_print() {
        let mut w = real(0.0, 5.0);
        w.decimal_places = Some(0);
        assert!(w.accepts(3.0) && !w.accepts(3.5) && !w.accepts(6.0));
        assert_eq!(w.range_text(), "0 .. 5 (whole)");
        let r = real(0.1, 50.0);
        assert!(r.accepts(0.1) && !r.accepts(f64::NAN) && !r.accepts(0.0));
        assert_eq!(r.range_text(), "0.1 .. 50");
        let mut c = real(0.0, 4.0);
        c.values = vec![
            ValueMeaning {
                value: 0.0,
                description: "none".into(),
            },
            ValueMeaning {
                value: 4.0,
                description: "LAND".into(),
            },
        ];
        assert!(c.accepts(4.0) && !c.accepts(2.0));
        assert_eq!(c.range_text(), "0 none, 4 LAND");
    }

    #[test]
    fn general_metadata_finds_the_parameter_file() {
        let json = r#"{"version":1,"metadataTypes":[{"type":1,"uri":"mftp://[;comp=1]metadata/parameters.json","fileCrc":5}]}"#;
        let g: GeneralMetadata = serde_json::from_str(json).expect("parses");
        let uri = g.parameter_uri().expect("listed");
        assert_eq!(mftp_path(uri), Some("metadata/parameters.json"));
        assert_eq!(mftp_path("https://x/y"), None);
        assert_eq!(mftp_path("mftp://a/b"), Some("a/b"));
    }
}
