//! The vehicle's own telemetry items on the wire: the NAMED_VALUE_FLOAT names and the layout of
//! the adapted weights in DEBUG_FLOAT_ARRAY. The vehicle sends with these and ground stations
//! read with them, so a name or a chunk size is written once.

use crate::dialect::DEBUG_FLOAT_ARRAY_DATA;

/// A NAMED_VALUE_FLOAT the vehicle sends with every telemetry burst, in [`NamedValue::ALL`]
/// order. Angles in rad.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum NamedValue {
    /// Unwrapped travel ψ (ATTITUDE yaw is wrapped to (−π, π]).
    Travel,
    /// Unwrapped travel target ψ*.
    TravelTarget,
    /// Elevation tracking error e_ε.
    ErrorElevation,
    /// Pitch tracking error e_θ.
    ErrorPitch,
    /// Travel tracking error e_ψ.
    ErrorTravel,
    /// ζ_ε: the running cost of the elevation error (docs/control.md).
    ZetaE,
    /// ζ_c: the running cost of the control effort.
    ZetaC,
    /// Virtual input v₁ (elevation).
    V1,
    /// Virtual input v₂ (travel).
    V2,
    /// Pitch loop output u₂.
    U2,
}

impl NamedValue {
    /// Every name, in the order they are sent.
    pub const ALL: [NamedValue; 10] = [
        NamedValue::Travel,
        NamedValue::TravelTarget,
        NamedValue::ErrorElevation,
        NamedValue::ErrorPitch,
        NamedValue::ErrorTravel,
        NamedValue::ZetaE,
        NamedValue::ZetaC,
        NamedValue::V1,
        NamedValue::V2,
        NamedValue::U2,
    ];

    /// The name field (at most 10 characters).
    pub fn name(self) -> &'static str {
        match self {
            NamedValue::Travel => "TRAVEL",
            NamedValue::TravelTarget => "TRAV_TGT",
            NamedValue::ErrorElevation => "ERR_E",
            NamedValue::ErrorPitch => "ERR_P",
            NamedValue::ErrorTravel => "ERR_T",
            NamedValue::ZetaE => "ZETA_E",
            NamedValue::ZetaC => "ZETA_C",
            NamedValue::V1 => "V1",
            NamedValue::V2 => "V2",
            NamedValue::U2 => "U2",
        }
    }

    /// The item a received name field stands for (surrounding NULs and spaces ignored).
    pub fn from_name(name: &str) -> Option<NamedValue> {
        let name = name.trim_matches(|c: char| c == '\0' || c.is_whitespace());
        NamedValue::ALL.into_iter().find(|v| v.name() == name)
    }
}

pub mod weights {
    //! The adapted weights of the active controller in DEBUG_FLOAT_ARRAY messages.
    //!
    //! Layout: the controller's weights concatenated axis by axis in [`WEIGHT_AXES`] order
    //! (elevation ε, pitch θ, travel ψ: the order of the angles everywhere else; each
    //! controller has its own count per axis and the messages do not carry the split), cut into chunks of [`WEIGHT_CHUNK`] floats. Chunk `k`
    //! (from 0) goes out with `array_id = k + 1` and name [`WEIGHTS_NAME`]; the last chunk is
    //! padded with zeros.

    use super::DEBUG_FLOAT_ARRAY_DATA;

    /// The DEBUG_FLOAT_ARRAY name field.
    pub const WEIGHTS_NAME: &str = "WEIGHTS";
    /// Floats per message: DEBUG_FLOAT_ARRAY's data field.
    pub const WEIGHT_CHUNK: usize = 58;
    /// Chunks a receiver keeps at most (bounds memory against a sender inventing ids).
    pub const MAX_CHUNKS: usize = 16;

    /// A control axis.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Axis {
        /// Elevation ε.
        Elevation,
        /// Pitch θ.
        Pitch,
        /// Travel ψ.
        Travel,
    }

    /// The order of the axes in the concatenated weights.
    pub const WEIGHT_AXES: [Axis; 3] = [Axis::Elevation, Axis::Pitch, Axis::Travel];

    /// The messages carrying `weights` (stamped `time_usec`).
    pub fn chunks(weights: &[f64], time_usec: u64) -> Vec<DEBUG_FLOAT_ARRAY_DATA> {
        weights
            .chunks(WEIGHT_CHUNK)
            .enumerate()
            .map(|(i, chunk)| {
                let mut data = [0.0f32; WEIGHT_CHUNK];
                for (d, w) in data.iter_mut().zip(chunk) {
                    *d = *w as f32;
                }
                DEBUG_FLOAT_ARRAY_DATA {
                    time_usec,
                    array_id: i as u16 + 1,
                    name: WEIGHTS_NAME.into(),
                    data,
                }
            })
            .collect()
    }

    /// Where one received message's floats go: the index of its first weight, or `None` if it
    /// is not a weights chunk (another name, `array_id` 0) or beyond [`MAX_CHUNKS`].
    pub fn offset(d: &DEBUG_FLOAT_ARRAY_DATA) -> Option<usize> {
        let name = d.name.to_str().unwrap_or("").trim();
        if name != WEIGHTS_NAME || d.array_id == 0 || usize::from(d.array_id) > MAX_CHUNKS {
            return None;
        }
        Some(usize::from(d.array_id - 1) * WEIGHT_CHUNK)
    }
}

#[cfg(test)]
mod tests {
    use super::weights::{WEIGHT_CHUNK, chunks, offset};
    use super::*;

    #[test]
    fn names_round_trip_and_fit_the_field() {
        for v in NamedValue::ALL {
            assert!(v.name().len() <= 10, "{v:?}");
            assert_eq!(NamedValue::from_name(v.name()), Some(v));
        }
        assert_eq!(
            NamedValue::from_name("TRAVEL\0\0\0\0"),
            Some(NamedValue::Travel)
        );
        assert_eq!(NamedValue::from_name("BAD"), None);
    }

    #[test]
    fn weights_chunk_and_reassemble() {
        let w: Vec<f64> = (0..70).map(f64::from).collect();
        let msgs = chunks(&w, 5);
        assert_eq!(msgs.len(), 2);
        let mut back = vec![0.0; 2 * WEIGHT_CHUNK];
        for m in &msgs {
            let at = offset(m).expect("a weights chunk");
            for (b, d) in back[at..].iter_mut().zip(m.data) {
                *b = f64::from(d);
            }
        }
        assert_eq!(&back[..70], w.as_slice());
        assert!(back[70..].iter().all(|x| *x == 0.0), "padding");
        let mut other = msgs[0].clone();
        other.array_id = 0;
        assert_eq!(offset(&other), None);
        other.array_id = 17;
        assert_eq!(offset(&other), None, "beyond the bound");
    }
}
