//! One-way messages the ground station sends (attitude set-points, in the wire form of
//! [`heli_protocol::station`], which also has our heartbeat), and the parameter layouts of
//! the commands it uses.

use heli_protocol::dialect::MavModeFlag;
use heli_protocol::{FlightMode, MavMessage, station};

use super::tx::Peer;

/// ARM_DISARM param2 that disarms in any mode.
pub const FORCE_DISARM: f32 = 21196.0;

/// ARM_DISARM params: p1 1 = arm / 0 = disarm, p2 = force.
pub fn arm_params(arm: bool, force: bool) -> (&'static str, [f32; 7]) {
    let what = match (arm, force) {
        (true, _) => "ARM",
        (false, false) => "DISARM",
        (false, true) => "DISARM (force)",
    };
    let p2 = if force { FORCE_DISARM } else { 0.0 };
    (
        what,
        [f32::from(u8::from(arm)), p2, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// DO_SET_MODE params: p1 CUSTOM_MODE_ENABLED, p2 our custom mode number.
pub fn mode_params(mode: FlightMode) -> [f32; 7] {
    let custom = f32::from(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits());
    [custom, mode.custom_mode() as f32, 0.0, 0.0, 0.0, 0.0, 0.0]
}

/// SET_ATTITUDE_TARGET to `peer` for elevation ε and travel ψ (rad)
/// ([`station::attitude_target`]).
pub fn setpoint(peer: Peer, elevation: f64, travel: f64, time_boot_ms: u32) -> MavMessage {
    let target = (peer.system, peer.component);
    MavMessage::SET_ATTITUDE_TARGET(station::attitude_target(
        elevation,
        travel,
        target,
        time_boot_ms,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use heli_protocol::angles::euler_from_quaternion;

    #[test]
    fn setpoint_carries_elevation_as_roll_and_travel_as_yaw() {
        let m = setpoint(
            Peer {
                system: 2,
                component: 1,
            },
            0.2,
            -1.0,
            0,
        );
        let MavMessage::SET_ATTITUDE_TARGET(s) = m else {
            panic!("not a setpoint");
        };
        assert_eq!((s.target_system, s.target_component), (2, 1));
        assert_eq!(s.type_mask.bits(), 1 | 2 | 4 | 64);
        let e = euler_from_quaternion(s.q).expect("unit");
        assert!((e.roll - 0.2).abs() < 1e-6 && (e.yaw + 1.0).abs() < 1e-6 && e.pitch.abs() < 1e-6);
    }

    #[test]
    fn command_layouts() {
        assert_eq!(arm_params(true, false).1[0], 1.0);
        assert_eq!(arm_params(false, true).1[..2], [0.0, 21196.0]);
        assert_eq!(mode_params(FlightMode::Track)[..2], [1.0, 2.0]);
    }
}
