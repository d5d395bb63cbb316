//! Why the vehicle does not take a set-point (SET_ATTITUDE_TARGET), as typed codes.
//!
//! SET_ATTITUDE_TARGET has no acknowledgement in MAVLink, so the vehicle tells the sender with a
//! STATUSTEXT (severity WARNING) whose text is a [`SetpointRefusal`]'s `Display`: a fixed
//! prefix per code, then the details for people. Ground stations recognise a refusal with
//! [`SetpointRefusal::code_of`], never by matching their own copy of the text. The texts are
//! the ones sent before these codes existed, so older ground stations keep working.

use std::fmt;

/// The kind of refusal, as a ground station tells them apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefusalCode {
    /// The vehicle is not in TRACK; set-points are ignored.
    NotTracking,
    /// A body rate that is not ignored by the type mask is not finite.
    BodyRate,
    /// The thrust is not ignored and not finite.
    Thrust,
    /// The attitude quaternion is not finite or not a unit quaternion.
    Quaternion,
    /// The elevation (ATTITUDE roll) is outside the envelope.
    Elevation,
    /// The travel (nearest unwrapped yaw) is beyond its limit.
    Travel,
}

/// Prefix of every refusal but [`RefusalCode::NotTracking`].
const REFUSED: &str = "setpoint refused: ";
/// Prefix of [`RefusalCode::NotTracking`].
const IGNORED: &str = "setpoint ignored in ";

/// A refusal with its details (angles in degrees, as shown).
#[derive(Debug, Clone, PartialEq)]
pub enum SetpointRefusal {
    /// Not in TRACK: `mode` is the mode's name.
    NotTracking {
        /// The current mode's name.
        mode: String,
    },
    /// A body rate is not finite.
    BodyRate,
    /// The thrust is not finite.
    Thrust,
    /// The quaternion has a component that is not finite.
    QuaternionNotFinite,
    /// The quaternion's norm is not 1.
    QuaternionNorm {
        /// Its norm.
        norm: f64,
    },
    /// Elevation outside `min..max`, degrees.
    Elevation {
        /// Asked, deg.
        deg: f64,
        /// Lowest allowed, deg.
        min: f64,
        /// Highest allowed, deg.
        max: f64,
    },
    /// Travel beyond ±`max`, degrees.
    Travel {
        /// Asked (unwrapped), deg.
        deg: f64,
        /// Limit, deg.
        max: f64,
    },
}

impl SetpointRefusal {
    /// Its code.
    pub fn code(&self) -> RefusalCode {
        match self {
            SetpointRefusal::NotTracking { .. } => RefusalCode::NotTracking,
            SetpointRefusal::BodyRate => RefusalCode::BodyRate,
            SetpointRefusal::Thrust => RefusalCode::Thrust,
            SetpointRefusal::QuaternionNotFinite | SetpointRefusal::QuaternionNorm { .. } => {
                RefusalCode::Quaternion
            }
            SetpointRefusal::Elevation { .. } => RefusalCode::Elevation,
            SetpointRefusal::Travel { .. } => RefusalCode::Travel,
        }
    }

    /// The code of a STATUSTEXT's text if it is a set-point refusal.
    pub fn code_of(text: &str) -> Option<RefusalCode> {
        if let Some(rest) = text.strip_prefix(IGNORED) {
            return rest
                .contains(": needs TRACK")
                .then_some(RefusalCode::NotTracking);
        }
        let rest = text.strip_prefix(REFUSED)?;
        [
            ("body rate", RefusalCode::BodyRate),
            ("thrust", RefusalCode::Thrust),
            ("quaternion", RefusalCode::Quaternion),
            ("elevation", RefusalCode::Elevation),
            ("travel", RefusalCode::Travel),
        ]
        .into_iter()
        .find(|(word, _)| rest.starts_with(word))
        .map(|(_, code)| code)
    }
}

impl fmt::Display for SetpointRefusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetpointRefusal::NotTracking { mode } => write!(f, "{IGNORED}{mode}: needs TRACK"),
            SetpointRefusal::BodyRate => write!(f, "{REFUSED}body rate not finite"),
            SetpointRefusal::Thrust => write!(f, "{REFUSED}thrust not finite"),
            SetpointRefusal::QuaternionNotFinite => write!(f, "{REFUSED}quaternion not finite"),
            SetpointRefusal::QuaternionNorm { norm } => {
                write!(f, "{REFUSED}quaternion norm {norm:.3}")
            }
            SetpointRefusal::Elevation { deg, min, max } => {
                write!(
                    f,
                    "{REFUSED}elevation {deg:.1} deg outside {min:.0}..{max:.0}"
                )
            }
            SetpointRefusal::Travel { deg, max } => {
                write!(f, "{REFUSED}travel {deg:.0} deg beyond {max:.0}")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_refusal_text_reads_back_as_its_code_from_its_first_chunk() {
        let all = [
            SetpointRefusal::NotTracking {
                mode: "HOLD".into(),
            },
            SetpointRefusal::BodyRate,
            SetpointRefusal::Thrust,
            SetpointRefusal::QuaternionNotFinite,
            SetpointRefusal::QuaternionNorm { norm: 1.5 },
            SetpointRefusal::Elevation {
                deg: 40.0,
                min: -27.0,
                max: 35.0,
            },
            SetpointRefusal::Travel {
                deg: 400.0,
                max: 360.0,
            },
        ];
        for r in &all {
            let text = r.to_string();
            assert_eq!(SetpointRefusal::code_of(&text), Some(r.code()), "{text}");
            // A long text is sent in 50-byte STATUSTEXT chunks: the first one tells the code.
            let first = &text[..text.len().min(50)];
            assert_eq!(SetpointRefusal::code_of(first), Some(r.code()), "{first}");
        }
        // The texts on the wire before the codes existed.
        assert_eq!(all[0].to_string(), "setpoint ignored in HOLD: needs TRACK");
        assert_eq!(
            all[5].to_string(),
            "setpoint refused: elevation 40.0 deg outside -27..35"
        );
        for other in [
            "setpoint",
            "mission complete: HOLD",
            "setpoint refused: other",
            "",
        ] {
            assert_eq!(SetpointRefusal::code_of(other), None, "{other}");
        }
    }
}
