//! What a ground station sends, in its wire form: its HEARTBEAT, a COMMAND_LONG, a PARAM_SET
//! and a set-point's SET_ATTITUDE_TARGET. `heli-gcs` sends these; the vehicle's tests, benches and
//! fuzz seeds build their ground-station traffic with the same functions, so both ends agree
//! on one encoding of a set-point (ε = roll, ψ = yaw, pitch 0, rates and thrust ignored).

use crate::MavMessage;
use crate::angles::{
    Euler, TYPE_MASK_IGNORE_BODY_RATES, TYPE_MASK_IGNORE_THROTTLE, quaternion_from_euler,
};
use crate::dialect::{
    AttitudeTargetTypemask, COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavModeFlag,
    MavParamType, MavState, MavType, PARAM_SET_DATA, SET_ATTITUDE_TARGET_DATA,
};
use crate::param_id::PARAM_ID_LEN;
use mavlink::types::CharArray;

/// A ground station's HEARTBEAT: no autopilot, active.
pub fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// COMMAND_LONG `command` with `params` (param1..param7) to `target` (system, component);
/// `confirmation` counts the retries (0 the first time).
pub fn command_long(
    command: MavCmd,
    params: [f32; 7],
    target: (u8, u8),
    confirmation: u8,
) -> MavMessage {
    let [param1, param2, param3, param4, param5, param6, param7] = params;
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1,
        param2,
        param3,
        param4,
        param5,
        param6,
        param7,
        command,
        target_system: target.0,
        target_component: target.1,
        confirmation,
    })
}

/// PARAM_SET of `param_id` (as [`crate::param_id::encode_param_id`] gives it) to `value`, a
/// REAL32 (every parameter of the vehicle is one), to `target` (system, component).
pub fn param_set(param_id: CharArray<PARAM_ID_LEN>, value: f32, target: (u8, u8)) -> MavMessage {
    MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: target.0,
        target_component: target.1,
        param_id,
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}

/// SET_ATTITUDE_TARGET for elevation ε = roll and travel ψ = yaw (rad) to `target`
/// (system, component); pitch is the autopilot's own and sent as 0; rates and thrust are
/// marked ignored. Travel goes wrapped in the quaternion: the vehicle takes the travel
/// nearest its present one.
pub fn attitude_target(
    elevation: f64,
    travel: f64,
    target: (u8, u8),
    time_boot_ms: u32,
) -> SET_ATTITUDE_TARGET_DATA {
    SET_ATTITUDE_TARGET_DATA {
        time_boot_ms,
        q: quaternion_from_euler(Euler::from_helicopter(elevation, 0.0, travel)),
        target_system: target.0,
        target_component: target.1,
        type_mask: AttitudeTargetTypemask::from_bits_retain(
            TYPE_MASK_IGNORE_BODY_RATES | TYPE_MASK_IGNORE_THROTTLE,
        ),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angles::euler_from_quaternion;

    #[test]
    fn a_heartbeat_says_ground_station() {
        let MavMessage::HEARTBEAT(h) = heartbeat() else {
            panic!("not a heartbeat")
        };
        assert_eq!(h.mavtype, MavType::MAV_TYPE_GCS);
        assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_INVALID);
    }

    #[test]
    fn a_command_carries_its_params_in_order() {
        let params = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let m = command_long(MavCmd::MAV_CMD_DO_SET_MODE, params, (2, 1), 3);
        let MavMessage::COMMAND_LONG(c) = m else {
            panic!("not a command")
        };
        let got = [
            c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
        ];
        assert_eq!(got, params);
        assert_eq!(
            (c.target_system, c.target_component, c.confirmation),
            (2, 1, 3)
        );
    }

    #[test]
    fn a_set_point_is_elevation_as_roll_and_wrapped_travel_as_yaw() {
        let s = attitude_target(0.2, 4.0, (1, 1), 9);
        assert_eq!(s.type_mask.bits(), 1 | 2 | 4 | 64);
        assert_eq!(s.time_boot_ms, 9);
        let e = euler_from_quaternion(s.q).expect("unit");
        let yaw = 4.0 - std::f64::consts::TAU;
        assert!((e.roll - 0.2).abs() < 1e-6 && (e.yaw - yaw).abs() < 1e-6 && e.pitch.abs() < 1e-6);
    }
}
