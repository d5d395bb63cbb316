//! What the vehicle says about itself: identity (HEARTBEAT, AUTOPILOT_VERSION,
//! PROTOCOL_VERSION, AVAILABLE_MODES/CURRENT_MODE) and the telemetry streams, all stamped
//! with the vehicle clock (`time_boot_ms` = simulated time).
//!
//! Angles: ATTITUDE roll = elevation ε, pitch = pitch θ, yaw = travel ψ wrapped to (−π, π];
//! the unwrapped travel goes out as NAMED_VALUE_FLOAT "TRAVEL". The named values and the weights
//! layout are `heli_protocol::telemetry`'s.

// Legacy messages and commands (SET_MODE, MISSION_ITEM, ...) are still sent by ground
// stations in use; answering them is the point, so their deprecation is not a warning here.
#![allow(deprecated)]

use super::mission::runner::RunState;
use super::streams::id;
use super::{Identity, ProtocolMachine, Snapshot};
use crate::health::Health;
use heli_protocol::FlightMode;
use heli_protocol::MavMessage;
use heli_protocol::angles::{Euler, TYPE_MASK_IGNORE_THROTTLE, quaternion_from_euler, wrap_pi};
use heli_protocol::dialect::*;
use heli_protocol::mavlink::MessageData;
use heli_protocol::telemetry::{NamedValue, weights};

/// AUTOPILOT_VERSION message id.
pub const AUTOPILOT_VERSION: u32 = AUTOPILOT_VERSION_DATA::ID;
/// PROTOCOL_VERSION message id.
pub const PROTOCOL_VERSION: u32 = PROTOCOL_VERSION_DATA::ID;
/// AVAILABLE_MODES message id.
pub const AVAILABLE_MODES: u32 = AVAILABLE_MODES_DATA::ID;

/// Capabilities advertised in AUTOPILOT_VERSION.
pub fn capabilities() -> MavProtocolCapability {
    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
        // The read-only FTP server (param.pck, component metadata): mav/ftp.rs.
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_FTP
}

/// The crate version as AUTOPILOT_VERSION's flight_sw_version: major.minor.patch in the top
/// three bytes, FIRMWARE_VERSION_TYPE_DEV (0) in the lowest.
fn sw_version() -> u32 {
    let part = |s: &str| s.parse::<u32>().unwrap_or(0) & 0xff;
    let v: Vec<&str> = env!("CARGO_PKG_VERSION").split('.').collect();
    let get = |i: usize| v.get(i).map(|s| part(s)).unwrap_or(0);
    (get(0) << 24) | (get(1) << 16) | (get(2) << 8)
}

/// AUTOPILOT_VERSION.
pub fn autopilot_version(id: &Identity) -> MavMessage {
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: capabilities(),
        uid: u64::from(id.system_id),
        flight_sw_version: sw_version(),
        ..Default::default()
    })
}

/// PROTOCOL_VERSION: MAVLink 2 (200), accepting 1 and 2.
pub fn protocol_version() -> MavMessage {
    MavMessage::PROTOCOL_VERSION(PROTOCOL_VERSION_DATA {
        version: 200,
        min_version: 100,
        max_version: 200,
        ..Default::default()
    })
}

fn standard_mode(m: FlightMode) -> MavStandardMode {
    match m {
        FlightMode::Mission => MavStandardMode::MAV_STANDARD_MODE_MISSION,
        FlightMode::Land => MavStandardMode::MAV_STANDARD_MODE_LAND,
        _ => MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD,
    }
}

/// AVAILABLE_MODES: all modes for `index` 0, else the one at `index` (1-based); empty if
/// there is none.
pub fn available_modes(index: u16) -> Vec<MavMessage> {
    let all = FlightMode::all();
    let n = all.len() as u8;
    all.iter()
        .enumerate()
        .filter(|(i, _)| index == 0 || usize::from(index) == i + 1)
        .map(|(i, &m)| {
            let properties = if m == FlightMode::Standby {
                // Entered by disarming, not by a mode change.
                MavModeProperty::MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
            } else {
                MavModeProperty::empty()
            };
            MavMessage::AVAILABLE_MODES(AVAILABLE_MODES_DATA {
                custom_mode: m.custom_mode(),
                properties,
                number_modes: n,
                mode_index: i as u8 + 1,
                standard_mode: standard_mode(m),
                mode_name: m.name().into(),
            })
        })
        .collect()
}

/// SYS_STATUS from the real counters: present = the control chain (and LOGGING with
/// `--log`); enabled = the control chain while armed, LOGGING while logging; health bits
/// cleared by loop overruns (rate control, attitude stabilization), plant refusals (motor
/// outputs) and a failed log. Drop rate and error counts as [`Health`] documents them.
pub fn sys_status(h: &Health, armed: bool) -> MavMessage {
    use MavSysStatusSensor as S;
    let control = S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    let logging = if h.logging.is_some() {
        S::MAV_SYS_STATUS_LOGGING
    } else {
        S::empty()
    };
    let mut healthy = control | logging;
    if !h.control_ok {
        healthy -= S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION;
    }
    if !h.motors_ok {
        healthy -= S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    }
    if h.logging == Some(false) {
        healthy -= S::MAV_SYS_STATUS_LOGGING;
    }
    let enabled = if armed { control } else { S::empty() };
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: control | logging,
        onboard_control_sensors_enabled: enabled | logging,
        onboard_control_sensors_health: healthy,
        voltage_battery: u16::MAX,
        current_battery: -1,
        battery_remaining: -1,
        drop_rate_comm: h.drop_rate_comm,
        errors_comm: h.errors_comm,
        errors_count1: h.errors_count[0],
        errors_count2: h.errors_count[1],
        errors_count3: h.errors_count[2],
        errors_count4: h.errors_count[3],
        ..Default::default()
    })
}

fn ms(now: f64) -> u32 {
    (now * 1000.0).round().clamp(0.0, u32::MAX as f64) as u32
}

fn us(now: f64) -> u64 {
    (now * 1e6).round().max(0.0) as u64
}

impl ProtocolMachine {
    /// HEARTBEAT.
    pub fn heartbeat(&self) -> MavMessage {
        let status = if self.flight.failsafe {
            MavState::MAV_STATE_CRITICAL
        } else if self.armed() {
            MavState::MAV_STATE_ACTIVE
        } else {
            MavState::MAV_STATE_STANDBY
        };
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.flight.mode.custom_mode(),
            mavtype: MavType::MAV_TYPE_HELICOPTER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            base_mode: heli_protocol::mode::base_mode(self.armed()),
            system_status: status,
            mavlink_version: 3,
        })
    }

    /// The message(s) of stream `msg` now; empty if `msg` is not a stream.
    pub(super) fn stream_message(&self, msg: u32, snap: &Snapshot) -> Vec<MavMessage> {
        let t = self.now;
        let a = snap.angles;
        let r = snap.rates;
        match msg {
            id::HEARTBEAT => vec![self.heartbeat()],
            id::SYS_STATUS => vec![sys_status(&snap.health, self.armed())],
            id::SYSTEM_TIME => vec![MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
                time_unix_usec: if self.id.unix_epoch_us == 0 {
                    0
                } else {
                    self.id.unix_epoch_us + us(t)
                },
                time_boot_ms: ms(t),
            })],
            id::ATTITUDE => vec![MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: ms(t),
                roll: a[0] as f32,
                pitch: a[1] as f32,
                yaw: wrap_pi(a[2]) as f32,
                rollspeed: r[0] as f32,
                pitchspeed: r[1] as f32,
                yawspeed: r[2] as f32,
            })],
            id::ATTITUDE_TARGET => {
                let e = snap.reference.elevation;
                let p = snap.pitch_ref();
                let tr = snap.reference.travel;
                let q = quaternion_from_euler(Euler::from_helicopter(e.pos, p.pos, tr.pos));
                vec![MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                    time_boot_ms: ms(t),
                    q,
                    body_roll_rate: e.vel as f32,
                    body_pitch_rate: p.vel as f32,
                    body_yaw_rate: tr.vel as f32,
                    thrust: 0.0,
                    type_mask: AttitudeTargetTypemask::from_bits_retain(TYPE_MASK_IGNORE_THROTTLE),
                })]
            }
            id::ACTUATOR_OUTPUT_STATUS => {
                let mut actuator = [0.0f32; 32];
                actuator[0] = snap.output.front as f32;
                actuator[1] = snap.output.back as f32;
                vec![MavMessage::ACTUATOR_OUTPUT_STATUS(
                    ACTUATOR_OUTPUT_STATUS_DATA {
                        time_usec: us(t),
                        active: 2,
                        actuator,
                    },
                )]
            }
            id::NAMED_VALUE_FLOAT => {
                let o = &snap.output;
                let value = |n: NamedValue| match n {
                    NamedValue::Travel => a[2],
                    NamedValue::TravelTarget => self.flight.target.1,
                    NamedValue::ErrorElevation => snap.errors[0],
                    NamedValue::ErrorPitch => snap.errors[1],
                    NamedValue::ErrorTravel => snap.errors[2],
                    NamedValue::ZetaE => snap.zeta_e,
                    NamedValue::ZetaC => snap.zeta_c,
                    NamedValue::V1 => o.v1,
                    NamedValue::V2 => o.v2,
                    NamedValue::U2 => o.u2,
                };
                NamedValue::ALL
                    .into_iter()
                    .map(|n| {
                        MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                            time_boot_ms: ms(t),
                            value: value(n) as f32,
                            name: n.name().into(),
                        })
                    })
                    .collect()
            }
            id::DEBUG_FLOAT_ARRAY => {
                let layout = weights::Layout::new(snap.weight_axes);
                weights::messages(&layout, &snap.weights, us(t))
                    .into_iter()
                    .map(MavMessage::DEBUG_FLOAT_ARRAY)
                    .collect()
            }
            id::MISSION_CURRENT => {
                let n = self.missions.items().len();
                let state = match (n, self.runner.state()) {
                    (0, _) => MissionState::MISSION_STATE_NO_MISSION,
                    (_, RunState::NotStarted) => MissionState::MISSION_STATE_NOT_STARTED,
                    (_, RunState::Active) => MissionState::MISSION_STATE_ACTIVE,
                    (_, RunState::Paused) => MissionState::MISSION_STATE_PAUSED,
                    (_, RunState::Complete) => MissionState::MISSION_STATE_COMPLETE,
                };
                vec![MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                    seq: self.runner.current(),
                    total: if n == 0 { u16::MAX } else { n as u16 },
                    mission_state: state,
                    mission_mode: if self.flight.mode == FlightMode::Mission {
                        1
                    } else {
                        2
                    },
                    mission_id: self.missions.id(),
                    ..Default::default()
                })]
            }
            id::CURRENT_MODE => vec![MavMessage::CURRENT_MODE(CURRENT_MODE_DATA {
                custom_mode: self.flight.mode.custom_mode(),
                intended_custom_mode: self.flight.intended.custom_mode(),
                standard_mode: standard_mode(self.flight.mode),
            })],
            _ => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(h: &Health, armed: bool) -> SYS_STATUS_DATA {
        match sys_status(h, armed) {
            MavMessage::SYS_STATUS(s) => s,
            m => panic!("not SYS_STATUS: {m:?}"),
        }
    }

    #[test]
    fn sys_status_carries_the_real_counters_and_health_bits() {
        use MavSysStatusSensor as S;
        let ok = status(&Health::default(), false);
        assert_eq!(ok.drop_rate_comm, 0);
        assert_eq!(
            ok.onboard_control_sensors_health,
            ok.onboard_control_sensors_present
        );
        assert!(ok.onboard_control_sensors_enabled.is_empty());
        assert!(
            !ok.onboard_control_sensors_present
                .contains(S::MAV_SYS_STATUS_LOGGING)
        );
        let bad = Health {
            drop_rate_comm: 1234,
            errors_comm: 7,
            errors_count: [1, 2, 3, 4],
            control_ok: false,
            motors_ok: false,
            logging: Some(false),
        };
        let s = status(&bad, true);
        assert_eq!(s.drop_rate_comm, 1234);
        assert_eq!(s.errors_comm, 7);
        assert_eq!(
            [
                s.errors_count1,
                s.errors_count2,
                s.errors_count3,
                s.errors_count4
            ],
            [1, 2, 3, 4]
        );
        assert!(
            s.onboard_control_sensors_present
                .contains(S::MAV_SYS_STATUS_LOGGING)
        );
        assert!(
            s.onboard_control_sensors_enabled
                .contains(S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | S::MAV_SYS_STATUS_LOGGING)
        );
        assert!(
            s.onboard_control_sensors_health.is_empty(),
            "{:?}",
            s.onboard_control_sensors_health
        );
    }
}
