//! Mission files: our readable TOML ([`toml_file`]) and the "QGC WPL 110" text format that
//! MAVProxy and QGroundControl exchange ([`wpl`]), both ways, and their mapping to the
//! vehicle's mission items.
//!
//! A mission is a list of [`Step`]s. An attitude step is MAV_CMD_NAV_ATTITUDE_TIME (42703):
//! param1 hold time s, param2 roll = elevation deg, param4 yaw = travel deg (absolute and
//! unwrapped: 720 is two turns). A delay step is MAV_CMD_NAV_DELAY (93): param1 seconds,
//! keeping the present target; MAV_CMD_CONDITION_DELAY (112), which the vehicle also flies,
//! is read as a delay too. Items use frame MAV_FRAME_MISSION (2). A bad file is an error
//! naming the line and field, and nothing is sent.

pub mod toml_file;
pub mod wpl;

use std::path::Path;

use heli_protocol::MavFrameEnum;
use heli_protocol::dialect::{MISSION_ITEM_INT_DATA, MavCmd, MavMissionType};

/// Longest hold or delay of one step, s (the vehicle's limit).
pub const MAX_STEP_TIME: f64 = 3600.0;
/// Elevation a step may name, deg (the vehicle's envelope is narrower and it says so).
pub const ELEVATION_LIMIT: f64 = 90.0;
/// Largest |travel| a step may name, deg (the vehicle's parameter maximum).
pub const TRAVEL_LIMIT: f64 = 360_000.0;

/// One step of a mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// Track elevation and travel (deg) and hold them `hold` seconds.
    Attitude {
        /// Elevation target ε*, deg.
        elevation: f64,
        /// Travel target ψ*, deg, absolute and unwrapped.
        travel: f64,
        /// Seconds from the step's start to the next step.
        hold: f64,
    },
    /// Keep the present target for `seconds`.
    Delay {
        /// Seconds.
        seconds: f64,
    },
}

/// A problem in a mission file, located.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {field}: {message}")]
pub struct FileError {
    /// The file (as given).
    pub file: String,
    /// 1-based line number.
    pub line: usize,
    /// The field at fault ("hold", "param1", "header"...).
    pub field: String,
    /// What is wrong and what is accepted.
    pub message: String,
}

/// Why a mission could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum MissionFileError {
    /// The file's content is wrong.
    #[error(transparent)]
    Bad(#[from] FileError),
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file name does not say which format to write.
    #[error(
        "{path}: unknown mission file type; use .toml for our format or .waypoints/.txt for QGC WPL 110"
    )]
    UnknownFormat {
        /// The file.
        path: String,
    },
}

/// Why an item does not map to a step.
pub fn check_step(step: &Step) -> Result<(), (&'static str, String)> {
    // Items carry f32: a hold must stay above 0 as the float that is sent (1e-300 s would
    // go out as 0 s, which the vehicle refuses), not only as the number in the file.
    let time_ok = |v: f64, zero_ok: bool| {
        v.is_finite() && (if zero_ok { v >= 0.0 } else { v as f32 > 0.0 }) && v <= MAX_STEP_TIME
    };
    match *step {
        Step::Attitude {
            elevation,
            travel,
            hold,
        } => {
            if !(elevation.is_finite() && elevation.abs() <= ELEVATION_LIMIT) {
                return Err((
                    "elevation",
                    format!("{elevation} is not an elevation; accepted -90 to 90 deg"),
                ));
            }
            if !(travel.is_finite() && travel.abs() <= TRAVEL_LIMIT) {
                return Err((
                    "travel",
                    format!("{travel} is not a travel; accepted -360000 to 360000 deg"),
                ));
            }
            if !time_ok(hold, false) {
                return Err((
                    "hold",
                    format!("{hold} s; accepted more than 0 up to {MAX_STEP_TIME} s"),
                ));
            }
        }
        Step::Delay { seconds } => {
            if !time_ok(seconds, true) {
                return Err((
                    "delay",
                    format!("{seconds} s; accepted 0 to {MAX_STEP_TIME} s"),
                ));
            }
        }
    }
    Ok(())
}

/// The mission item of a step (seq and targets are filled in by the upload).
pub fn to_item(step: &Step) -> MISSION_ITEM_INT_DATA {
    let base = MISSION_ITEM_INT_DATA {
        frame: MavFrameEnum::MAV_FRAME_MISSION,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    };
    match *step {
        Step::Attitude {
            elevation,
            travel,
            hold,
        } => MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_NAV_ATTITUDE_TIME,
            param1: hold as f32,
            param2: elevation as f32,
            param4: travel as f32,
            ..base
        },
        Step::Delay { seconds } => MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_NAV_DELAY,
            param1: seconds as f32,
            ..base
        },
    }
}

/// The items of a mission.
pub fn to_items(steps: &[Step]) -> Vec<MISSION_ITEM_INT_DATA> {
    steps.iter().map(to_item).collect()
}

/// An f32 as the shortest decimal that reads back as it (so 12.3 stays 12.3, not
/// 12.300000190734863).
pub fn f32_to_f64(v: f32) -> f64 {
    format!("{v}").parse().unwrap_or(f64::from(v))
}

/// The step of an item; `Err((field, message))` for items no step can express.
pub fn from_item(item: &MISSION_ITEM_INT_DATA) -> Result<Step, (&'static str, String)> {
    let step = match item.command {
        MavCmd::MAV_CMD_NAV_ATTITUDE_TIME => Step::Attitude {
            elevation: f32_to_f64(item.param2),
            travel: f32_to_f64(item.param4),
            hold: f32_to_f64(item.param1),
        },
        MavCmd::MAV_CMD_NAV_DELAY | MavCmd::MAV_CMD_CONDITION_DELAY => Step::Delay {
            seconds: f32_to_f64(item.param1),
        },
        other => {
            return Err((
                "command",
                format!(
                    "{} ({other:?}) is not a helicopter step; accepted 42703 NAV_ATTITUDE_TIME, 93 NAV_DELAY, 112 CONDITION_DELAY",
                    other as u32
                ),
            ));
        }
    };
    check_step(&step)?;
    Ok(step)
}

/// Read a mission file: QGC WPL 110 if it starts with its header, our TOML otherwise.
pub fn load(path: &Path) -> Result<Vec<Step>, MissionFileError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| MissionFileError::Io {
        path: name.clone(),
        source,
    })?;
    let steps = if text.trim_start().starts_with("QGC WPL") {
        wpl::parse(&name, &text)?
    } else {
        toml_file::parse(&name, &text)?
    };
    Ok(steps)
}

/// The text of `steps` in the format the file name asks for.
pub fn render_for(path: &Path, steps: &[Step]) -> Result<String, MissionFileError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("toml") => Ok(toml_file::render(steps)),
        Some("waypoints" | "wpl" | "txt" | "mission") => Ok(wpl::render(steps)),
        _ => Err(MissionFileError::UnknownFormat {
            path: path.display().to_string(),
        }),
    }
}

/// Write `steps` to `path` in the format its extension names.
pub fn save(path: &Path, steps: &[Step]) -> Result<(), MissionFileError> {
    let text = render_for(path, steps)?;
    std::fs::write(path, text).map_err(|source| MissionFileError::Io {
        path: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_too_small_for_a_mission_item_is_refused() {
        // Found by fuzzing (mission_file): 1e-300 s loaded, then uploaded as 0 s.
        let step = Step::Attitude {
            elevation: 1.0,
            travel: 2.0,
            hold: 1e-300,
        };
        let (field, _) = check_step(&step).expect_err("refused");
        assert_eq!(field, "hold");
        let text = "[[step]]\nelevation = 1.0\ntravel = 2.0\nhold = 1e-300\n";
        assert!(toml_file::parse("m.toml", text).is_err());
        assert!(
            check_step(&Step::Delay { seconds: 1e-300 }).is_ok(),
            "a delay may be 0"
        );
    }

    #[test]
    fn items_carry_the_protocols_fields() {
        let it = to_item(&Step::Attitude {
            elevation: 10.0,
            travel: 720.0,
            hold: 5.0,
        });
        assert_eq!(it.command as u32, 42703);
        assert_eq!((it.param1, it.param2, it.param4), (5.0, 10.0, 720.0));
        assert_eq!(it.frame as u32, 2);
        assert_eq!(it.autocontinue, 1);
        let d = to_item(&Step::Delay { seconds: 2.5 });
        assert_eq!((d.command as u32, d.param1), (93, 2.5));
        assert_eq!(from_item(&d), Ok(Step::Delay { seconds: 2.5 }));
        let mut cond = d.clone();
        cond.command = MavCmd::MAV_CMD_CONDITION_DELAY;
        assert_eq!(from_item(&cond), Ok(Step::Delay { seconds: 2.5 }));
    }

    #[test]
    fn f32_values_come_back_short() {
        let it = to_item(&Step::Attitude {
            elevation: 12.3,
            travel: -0.1,
            hold: 1.7,
        });
        assert_eq!(
            from_item(&it),
            Ok(Step::Attitude {
                elevation: 12.3,
                travel: -0.1,
                hold: 1.7
            })
        );
    }

    #[test]
    fn bad_items_name_the_field() {
        let mut it = to_item(&Step::Delay { seconds: 1.0 });
        it.command = MavCmd::MAV_CMD_NAV_WAYPOINT;
        assert_eq!(from_item(&it).map_err(|e| e.0), Err("command"));
        let bad = Step::Attitude {
            elevation: 0.0,
            travel: 0.0,
            hold: 0.0,
        };
        assert_eq!(check_step(&bad).map_err(|e| e.0), Err("hold"));
        let bad = Step::Attitude {
            elevation: f64::NAN,
            travel: 0.0,
            hold: 1.0,
        };
        assert_eq!(check_step(&bad).map_err(|e| e.0), Err("elevation"));
        assert_eq!(
            check_step(&Step::Delay { seconds: -1.0 }).map_err(|e| e.0),
            Err("delay")
        );
    }
}
