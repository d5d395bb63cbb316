//! The state machine driven with messages and a hand-advanced vehicle clock: no sockets.
//! The harness plays an ideal plant (the measured attitude jumps to each target) so that
//! LAND and missions can be followed to the end.

// Legacy messages and commands (SET_MODE, MISSION_ITEM, ...) are still sent by ground
// stations in use; answering them is the point, so their deprecation is not a warning here.
#![allow(deprecated)]

use super::*;
use crate::link::{Inbound, InboundMessage};
use heli_protocol::dialect::*;
use heli_protocol::param_id::{decode_param_id, encode_param_id};
use heli_protocol::telemetry::weights;
use heli_protocol::{MavHeader, station};
use std::f64::consts::PI;

const DT: f64 = 0.01;
const GCS_PEER: PeerId = 1;

pub(super) struct H {
    v: ProtocolMachine,
    now: f64,
    snap: Snapshot,
    effects: Vec<Effect>,
    /// The set-points last seen.
    target: (f64, f64),
    seq: u8,
}

fn id() -> Identity {
    Identity {
        system_id: 1,
        component_id: 1,
        unix_epoch_us: 0,
    }
}

/// `message` from the ground station (GCS_PEER, 255/190, sequence 0) as the link delivers it.
fn gcs_inbound(message: InboundMessage) -> Inbound {
    Inbound::from_ground_station(GCS_PEER, message)
}

impl H {
    fn new() -> Self {
        Self::with(ParamStore::default())
    }

    fn with(params: ParamStore) -> Self {
        let mut v = ProtocolMachine::new(id(), params, 0.0);
        v.set_persistence(Persistence::File);
        Self {
            v,
            now: 0.0,
            snap: Snapshot::default(),
            effects: Vec::new(),
            target: (0.0, 0.0),
            seq: 0,
        }
    }

    /// Take the effects, and fly perfectly: a new set-point is reached at once.
    fn absorb(&mut self) {
        if self.v.target() != self.target {
            self.target = self.v.target();
            self.snap.angles[0] = self.target.0;
            self.snap.angles[2] = self.target.1;
        }
        for e in self.v.take_effects() {
            if e == Effect::Disarm {
                self.snap.rates = [0.0; 3];
            }
            self.effects.push(e);
        }
    }

    fn from(&mut self, peer: PeerId, sys: u8, msg: MavMessage) -> Vec<(Destination, Outbound)> {
        self.peer_says(peer, sys, msg, false)
    }

    fn peer_says(
        &mut self,
        peer: PeerId,
        sys: u8,
        msg: MavMessage,
        signed: bool,
    ) -> Vec<(Destination, Outbound)> {
        self.seq = self.seq.wrapping_add(1);
        let inbound = Inbound {
            peer,
            header: MavHeader {
                system_id: u32::from(sys),
                component_id: 190,
                sequence: self.seq,
            },
            message: InboundMessage::Known(msg),
            signed,
        };
        let mut out = self.v.handle(&inbound, self.now, &self.snap);
        out.extend(self.absorb_and_save());
        out
    }

    /// Take the effects; a save is done at once (the driver does it at the next tick) and
    /// what the state machine releases after it is returned.
    fn absorb_and_save(&mut self) -> Vec<(Destination, Outbound)> {
        let before = self.effects.len();
        self.absorb();
        if self.effects[before..].contains(&Effect::SaveParams) {
            self.v.params_saved(Ok(()))
        } else {
            Vec::new()
        }
    }

    /// Armed and in TRACK.
    fn tracking() -> H {
        let mut h = H::new();
        h.arm();
        assert_eq!(h.mode(FlightMode::Track), MavResult::MAV_RESULT_ACCEPTED);
        h
    }

    fn send(&mut self, msg: MavMessage) -> Vec<(Destination, Outbound)> {
        self.from(GCS_PEER, 255, msg)
    }

    /// One control tick at the present time, then the clock moves on by one period.
    fn tick(&mut self) -> Vec<(Destination, Outbound)> {
        let out = self.v.tick(self.now, &self.snap);
        self.absorb();
        self.now += DT;
        out
    }

    /// Run for `seconds`, optionally with a GCS heartbeat each simulated second.
    fn run(&mut self, seconds: f64, heartbeats: bool) -> Vec<(Destination, Outbound)> {
        let mut all = Vec::new();
        let n = (seconds / DT).round() as usize;
        for k in 0..n {
            if heartbeats && k % 100 == 0 {
                all.extend(self.send(gcs_heartbeat()));
            }
            all.extend(self.tick());
        }
        all
    }

    /// COMMAND_LONG `command` (param1, param2; the rest 0) to system 1: everything it caused.
    fn command(
        &mut self,
        command: MavCmd,
        param1: f32,
        param2: f32,
    ) -> Vec<(Destination, Outbound)> {
        let params = [param1, param2, 0.0, 0.0, 0.0, 0.0, 0.0];
        self.send(station::command_long(command, params, (1, 0), 0))
    }

    fn cmd(&mut self, command: MavCmd, p: [f32; 7], confirmation: u8) -> MavResult {
        let out = self.send(station::command_long(command, p, (1, 1), confirmation));
        let acks: Vec<_> = msgs(&out)
            .into_iter()
            .filter_map(|m| match m {
                MavMessage::COMMAND_ACK(a) => Some(a),
                _ => None,
            })
            .collect();
        assert_eq!(
            acks.len(),
            1,
            "exactly one COMMAND_ACK for {command:?}: {out:?}"
        );
        assert_eq!(acks[0].command, command);
        assert_eq!(
            (acks[0].target_system, acks[0].target_component),
            (255, 190)
        );
        acks[0].result
    }

    /// Tick until the vehicle has seen the plant at rest long enough to arm.
    fn settle(&mut self) {
        for _ in 0..200 {
            if self
                .v
                .flight
                .rest
                .is_some_and(|(since, _)| self.now - since > flight::REST_DWELL + DT)
            {
                return;
            }
            self.tick();
        }
        panic!("never at rest: {:?}", self.snap);
    }

    fn arm(&mut self) {
        self.settle();
        assert_eq!(
            self.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0), 0),
            MavResult::MAV_RESULT_ACCEPTED
        );
    }

    fn mode(&mut self, m: FlightMode) -> MavResult {
        self.cmd(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, m.custom_mode() as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
            0,
        )
    }

    fn count_effect(&self, f: impl Fn(&Effect) -> bool) -> usize {
        self.effects.iter().filter(|e| f(e)).count()
    }
}

fn p1(v: f32) -> [f32; 7] {
    [v, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
}

fn gcs_heartbeat() -> MavMessage {
    station::heartbeat()
}

fn msgs(out: &[(Destination, Outbound)]) -> Vec<MavMessage> {
    out.iter()
        .filter_map(|(_, o)| match o {
            Outbound::Message(m) => Some(m.clone()),
            Outbound::RawCommandAck { .. } | Outbound::Patched { .. } => None,
        })
        .collect()
}

fn texts(out: &[(Destination, Outbound)]) -> Vec<String> {
    msgs(out)
        .into_iter()
        .filter_map(|m| match m {
            MavMessage::STATUSTEXT(s) => {
                let end = s.text.iter().position(|b| *b == 0).unwrap_or(50);
                Some(String::from_utf8_lossy(&s.text[..end]).into_owned())
            }
            _ => None,
        })
        .collect()
}

fn count_id(out: &[(Destination, Outbound)], msg_id: u32) -> usize {
    out.iter().filter(|(_, o)| o.message_id() == msg_id).count()
}

/// Messages `msg_id` that reach `peer` (to all, to all but others, or to it).
fn count_to(out: &[(Destination, Outbound)], peer: PeerId, msg_id: u32) -> usize {
    out.iter()
        .filter(|(d, o)| {
            o.message_id() == msg_id
                && match d {
                    Destination::All => true,
                    Destination::AllExcept(except) => !except.contains(&peer),
                    Destination::Peer(p) => *p == peer,
                }
        })
        .count()
}

fn setpoint(elev_deg: f64, travel_deg: f64) -> SET_ATTITUDE_TARGET_DATA {
    station::attitude_target(elev_deg.to_radians(), travel_deg.to_radians(), (1, 1), 0)
}

// ---------------------------------------------------------------- identity

#[test]
fn heartbeat_identity_at_one_hertz() {
    let mut h = H::new();
    let out = h.run(10.0, false);
    let beats: Vec<_> = msgs(&out)
        .into_iter()
        .filter_map(|m| match m {
            MavMessage::HEARTBEAT(b) => Some(b),
            _ => None,
        })
        .collect();
    assert_eq!(beats.len(), 10);
    let b = &beats[0];
    assert_eq!(b.mavtype, MavType::MAV_TYPE_HELICOPTER);
    assert_eq!(b.autopilot, MavAutopilot::MAV_AUTOPILOT_GENERIC);
    assert_eq!(b.base_mode.bits(), 1);
    assert_eq!(b.custom_mode, 0);
    assert_eq!(b.system_status, MavState::MAV_STATE_STANDBY);
    assert!(out.iter().all(|(d, _)| *d == Destination::All));
    h.arm();
    let out = h.run(1.0, true);
    let b = msgs(&out).into_iter().find_map(|m| match m {
        MavMessage::HEARTBEAT(b) => Some(b),
        _ => None,
    });
    let b = b.expect("a heartbeat");
    assert_eq!(b.base_mode.bits(), 129);
    assert_eq!(b.custom_mode, FlightMode::Hold.custom_mode());
    assert_eq!(b.system_status, MavState::MAV_STATE_ACTIVE);
}

#[test]
fn requested_identity_messages() {
    let mut h = H::new();
    let out = h.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0, 0.0);
    let m = msgs(&out);
    assert!(
        matches!(&m[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED)
    );
    match &m[1] {
        MavMessage::AUTOPILOT_VERSION(v) => {
            let caps = v.capabilities.bits();
            for bit in [8192u64, 4, 8, 64, 131072] {
                assert!(caps & bit == bit, "capability {bit} missing in {caps}");
            }
        }
        other => panic!("{other:?}"),
    }
    assert!(
        out.iter().all(|(d, _)| *d == Destination::Peer(GCS_PEER)),
        "answers go to the asker"
    );
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, p1(1.0), 0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, p1(300.0), 0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, p1(65000.0), 0),
        MavResult::MAV_RESULT_DENIED
    );
    // AVAILABLE_MODES: all five, or one by index.
    let out = h.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 435.0, 0.0);
    let modes: Vec<_> = msgs(&out)
        .into_iter()
        .filter_map(|m| match m {
            MavMessage::AVAILABLE_MODES(a) => Some((
                a.mode_index,
                a.custom_mode,
                a.mode_name.to_str().unwrap_or("").to_string(),
            )),
            _ => None,
        })
        .collect();
    assert_eq!(modes.len(), 5);
    assert_eq!(modes[2], (3, 2, "TRACK".to_string()));
    let out = h.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 435.0, 2.0);
    assert_eq!(count_id(&out, 435), 1);
}

#[test]
fn timesync_is_answered_on_the_vehicle_clock() {
    let mut h = H::new();
    h.run(2.5, false);
    let out = h.send(MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: 0,
        ts1: 12345,
        target_system: 0,
        target_component: 0,
    }));
    match &msgs(&out)[..] {
        [MavMessage::TIMESYNC(t)] => {
            assert_eq!(t.ts1, 12345);
            assert_eq!(t.tc1, 2_500_000_000);
        }
        other => panic!("{other:?}"),
    }
    // A reply (tc1 ≠ 0) is not answered.
    assert!(
        h.send(MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: 5,
            ts1: 1,
            target_system: 0,
            target_component: 0
        }))
        .is_empty()
    );
}

// ---------------------------------------------------------------- commands

#[test]
fn unknown_and_misaddressed_commands() {
    let mut h = H::new();
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_NAV_WAYPOINT, p1(0.0), 0),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_GET_HOME_POSITION, p1(0.0), 0),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    let inbound = gcs_inbound(InboundMessage::UnknownCommand {
        command: 55555,
        target_system: 1,
        target_component: 1,
    });
    let out = h.v.handle(&inbound, 0.0, &h.snap);
    assert_eq!(
        out,
        vec![(
            Destination::Peer(GCS_PEER),
            Outbound::RawCommandAck {
                command: 55555,
                result: 3,
                target_system: 255,
                target_component: 190
            }
        )]
    );
    let other = Inbound {
        message: InboundMessage::UnknownCommand {
            command: 55555,
            target_system: 9,
            target_component: 1,
        },
        ..inbound
    };
    assert!(h.v.handle(&other, 0.0, &h.snap).is_empty());
    // A typed command for system 9 is ignored entirely.
    let out = h.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        param1: 1.0,
        target_system: 9,
        target_component: 1,
        ..Default::default()
    }));
    assert!(out.is_empty());
    assert_eq!(h.v.mode(), FlightMode::Standby);
    // Broadcast is accepted.
    h.settle();
    let out = h.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        param1: 1.0,
        ..Default::default()
    }));
    assert_eq!(count_id(&out, 77), 1);
    assert!(h.v.armed());
}

#[test]
fn retries_are_answered_once_each_and_executed_once() {
    let mut h = H::new();
    h.arm();
    let r = h.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0), 1);
    assert_eq!(r, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(h.count_effect(|e| *e == Effect::Arm), 1);
    // A refused command's retry gets the same refusal, without a second STATUSTEXT flood.
    assert_eq!(h.mode(FlightMode::Mission), MavResult::MAV_RESULT_DENIED);
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            1
        ),
        MavResult::MAV_RESULT_DENIED
    );
    // After a mode change by something else, the same command is new again.
    assert_eq!(h.mode(FlightMode::Track), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(h.mode(FlightMode::Hold), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(h.mode(FlightMode::Track), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(h.v.mode(), FlightMode::Track);
    // Outside the window a repeat executes again.
    h.run(RETRY_WINDOW_PLUS, true);
    assert_eq!(h.v.mode(), FlightMode::Track);
}

const RETRY_WINDOW_PLUS: f64 = commands::RETRY_WINDOW + 0.5;

#[test]
fn arming_and_refused_transitions() {
    let mut h = H::new();
    for m in [
        FlightMode::Hold,
        FlightMode::Track,
        FlightMode::Mission,
        FlightMode::Land,
    ] {
        assert_eq!(
            h.mode(m),
            MavResult::MAV_RESULT_DENIED,
            "{m} while disarmed"
        );
    }
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, 42.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_DENIED
    );
    // Moving: temporarily rejected.
    h.snap.rates = [0.5, 0.0, 0.0];
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0), 0),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    h.snap.rates = [0.0; 3];
    h.snap.angles = [-0.3, 0.0, 7.0];
    h.arm();
    assert_eq!(h.v.mode(), FlightMode::Hold);
    assert_eq!(h.v.target(), (-0.3, 7.0), "HOLD at the measured attitude");
    assert!(h.effects.contains(&Effect::Arm));
    assert_eq!(h.mode(FlightMode::Standby), MavResult::MAV_RESULT_DENIED);
    assert_eq!(
        h.mode(FlightMode::Mission),
        MavResult::MAV_RESULT_DENIED,
        "no mission"
    );
    let out = h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0);
    assert!(
        texts(&out).iter().any(|t| t.contains("DISARM refused")),
        "{:?}",
        texts(&out)
    );
    assert!(h.v.armed());
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(!h.v.armed());
    assert!(h.effects.contains(&Effect::Disarm));
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(0.5), 0),
        MavResult::MAV_RESULT_DENIED
    );
}

#[test]
fn legacy_set_mode_is_acknowledged() {
    let mut h = H::new();
    h.arm();
    let out = h.send(MavMessage::SET_MODE(SET_MODE_DATA {
        custom_mode: 2,
        target_system: 1,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    }));
    assert!(out.contains(&(
        Destination::Peer(GCS_PEER),
        Outbound::RawCommandAck {
            command: 11,
            result: 0,
            target_system: 255,
            target_component: 190
        }
    )));
    assert_eq!(h.v.mode(), FlightMode::Track);
    let out = h.send(MavMessage::SET_MODE(SET_MODE_DATA {
        custom_mode: 0,
        target_system: 1,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    }));
    assert!(out.iter().any(|(_, o)| matches!(
        o,
        Outbound::RawCommandAck {
            command: 11,
            result: 2,
            ..
        }
    )));
    // For another system: ignored.
    assert!(
        h.send(MavMessage::SET_MODE(SET_MODE_DATA {
            custom_mode: 1,
            target_system: 5,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        }))
        .is_empty()
    );
}

// ---------------------------------------------------------------- setpoints

#[test]
fn setpoints_in_track_with_refusals_changing_nothing() {
    let mut h = H::new();
    h.arm();
    // In HOLD a setpoint is ignored with a reason.
    let out = h.send(MavMessage::SET_ATTITUDE_TARGET(setpoint(10.0, 30.0)));
    assert!(texts(&out)[0].contains("needs TRACK"));
    assert_eq!(h.v.target(), (0.0, 0.0));
    assert_eq!(h.mode(FlightMode::Track), MavResult::MAV_RESULT_ACCEPTED);
    h.send(MavMessage::SET_ATTITUDE_TARGET(setpoint(10.0, 30.0)));
    let (e, t) = h.v.target();
    assert!((e - 10f64.to_radians()).abs() < 1e-5 && (t - 30f64.to_radians()).abs() < 1e-5);
    let before = h.v.target();
    let mut bad = Vec::new();
    let mut nan = setpoint(0.0, 0.0);
    nan.q[1] = f32::NAN;
    bad.push(nan);
    bad.push(setpoint(60.0, 0.0));
    bad.push(setpoint(-40.0, 0.0));
    let mut zero = setpoint(0.0, 0.0);
    zero.q = [0.0; 4];
    bad.push(zero);
    let mut rates = setpoint(0.0, 0.0);
    rates.type_mask = AttitudeTargetTypemask::from_bits_retain(64);
    rates.body_yaw_rate = f32::INFINITY;
    bad.push(rates);
    for (i, b) in bad.into_iter().enumerate() {
        h.now += 2.0; // past the STATUSTEXT repeat limit
        let out = h.send(MavMessage::SET_ATTITUDE_TARGET(b));
        assert_eq!(h.v.target(), before, "case {i}");
        assert!(
            texts(&out)
                .iter()
                .any(|t| t.starts_with("setpoint refused")),
            "case {i}: {:?}",
            texts(&out)
        );
    }
    // Attitude ignored: nothing to do. Misaddressed: ignored.
    let mut ign = setpoint(5.0, 5.0);
    ign.type_mask = AttitudeTargetTypemask::from_bits_retain(128 | 64 | 7);
    assert!(h.send(MavMessage::SET_ATTITUDE_TARGET(ign)).is_empty());
    let mut other = setpoint(5.0, 5.0);
    other.target_system = 3;
    assert!(h.send(MavMessage::SET_ATTITUDE_TARGET(other)).is_empty());
    assert_eq!(h.v.target(), before);
}

#[test]
fn travel_setpoints_take_the_nearest_turn() {
    let mut h = H::tracking();
    h.snap.angles[2] = 4.0 * PI + 0.1; // two turns and a bit
    h.send(MavMessage::SET_ATTITUDE_TARGET(setpoint(0.0, -10.0)));
    let t = h.v.target().1;
    assert!((t - (4.0 * PI - 10f64.to_radians())).abs() < 1e-5, "{t}");
    h.snap.angles[2] = -2.0 * PI;
    h.send(MavMessage::SET_ATTITUDE_TARGET(setpoint(0.0, 170.0)));
    let t = h.v.target().1;
    assert!((t - (-2.0 * PI + 170f64.to_radians())).abs() < 1e-5, "{t}");
}

// ---------------------------------------------------------------- params

fn param_values(out: &[(Destination, Outbound)]) -> Vec<(String, f32, u16, u16)> {
    msgs(out)
        .into_iter()
        .filter_map(|m| match m {
            MavMessage::PARAM_VALUE(p) => {
                assert_eq!(p.param_type, MavParamType::MAV_PARAM_TYPE_REAL32);
                Some((
                    decode_param_id(&p.param_id).unwrap(),
                    p.param_value,
                    p.param_index,
                    p.param_count,
                ))
            }
            _ => None,
        })
        .collect()
}

fn param_set(name: &str, v: f32) -> MavMessage {
    station::param_set(encode_param_id(name).unwrap(), v, (1, 1))
}

#[test]
fn parameter_list_read_and_set() {
    let mut h = H::new();
    let n = h.v.params().len();
    let out = h.send(MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    }));
    let all = param_values(&out);
    assert_eq!(all.len(), n);
    for (i, (_, _, index, count)) in all.iter().enumerate() {
        assert_eq!((*index as usize, *count as usize), (i, n));
    }
    let read = |h: &mut H, name: &str, index: i16| {
        let id = if name.is_empty() {
            [0u8; 16].into()
        } else {
            encode_param_id(name).unwrap()
        };
        param_values(
            &h.send(MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: index,
                target_system: 1,
                target_component: 1,
                param_id: id,
            })),
        )
    };
    let by_name = read(&mut h, "REF_WN", -1);
    assert_eq!(by_name.len(), 1);
    assert_eq!(by_name[0].1, 5.0);
    let by_index = read(&mut h, "", by_name[0].2 as i16);
    assert_eq!(by_index, by_name);
    assert!(read(&mut h, "NO_SUCH", -1).is_empty());

    let out = h.send(param_set("REF_WN", 3.0));
    assert_eq!(param_values(&out)[0].1, 3.0);
    assert!(
        out.iter()
            .any(|(d, o)| *d == Destination::All && o.message_id() == 22),
        "PARAM_VALUE goes to everyone"
    );
    assert!(
        h.effects
            .iter()
            .any(|e| matches!(e, Effect::SetGains(g) if g.reference.omega_n == 3.0))
    );
    assert!(h.effects.contains(&Effect::SaveParams));

    for (v, why) in [(f32::NAN, "not finite"), (1e9, "range"), (-1.0, "range")] {
        h.now += 2.0;
        let out = h.send(param_set("REF_WN", v));
        assert_eq!(param_values(&out)[0].1, 3.0, "unchanged value echoed");
        assert!(
            texts(&out)
                .iter()
                .any(|t| t.contains("REF_WN") && t.contains(why)),
            "{:?}",
            texts(&out)
        );
    }
    let out = h.send(param_set("BOGUS", 1.0));
    assert!(param_values(&out).is_empty());
    assert!(texts(&out)[0].contains("unknown parameter BOGUS"));

    h.send(param_set("CTRL_TYPE", 1.0));
    assert!(h.effects.contains(&Effect::SetController(
        crate::control::registry::ControllerKind::T1
    )));
}

// ---------------------------------------------------------------- intervals

#[test]
fn message_intervals_are_set_read_and_honoured() {
    let mut h = H::new();
    let out = h.run(10.0, false);
    assert_eq!(
        count_to(&out, GCS_PEER, 30),
        200,
        "ATTITUDE at SR_ATTITUDE = 20 Hz"
    );
    assert_eq!(count_id(&out, 1), 10);
    assert_eq!(count_id(&out, 436), 5, "CURRENT_MODE at 0.5 Hz");
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [30.0, 100_000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let out = h.run(10.0, false);
    assert_eq!(count_to(&out, GCS_PEER, 30), 100);
    let out = h.command(MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL, 30.0, 0.0);
    assert!(msgs(&out).iter().any(|m| matches!(m, MavMessage::MESSAGE_INTERVAL(i) if i.message_id == 30 && i.interval_us == 100_000)));
    h.cmd(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [30.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        0,
    );
    assert_eq!(count_to(&h.run(2.0, false), GCS_PEER, 30), 0);
    h.cmd(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        0,
    );
    assert_eq!(count_to(&h.run(1.0, false), GCS_PEER, 30), 20);
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [22.0, 1000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [30.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_DENIED
    );
    // The SR_ parameter moves the default.
    h.send(param_set("SR_ATTITUDE", 5.0));
    assert_eq!(count_to(&h.run(2.0, false), GCS_PEER, 30), 10);
}

#[test]
fn telemetry_content_maps_the_axes() {
    let mut h = H::new();
    h.snap.angles = [0.2, -0.1, 3.0 * PI];
    h.snap.rates = [0.01, 0.02, 0.03];
    h.snap.output.front = 2.5;
    h.snap.output.back = 2.0;
    h.snap.weights = (0..70).map(f64::from).collect();
    h.snap.weight_axes = [26, 25, 19];
    let out = h.run(1.0, false);
    let m = msgs(&out);
    let att = m
        .iter()
        .find_map(|m| {
            if let MavMessage::ATTITUDE(a) = m {
                Some(a.clone())
            } else {
                None
            }
        })
        .unwrap();
    assert_eq!((att.roll, att.pitch), (0.2, -0.1));
    assert!(
        (f64::from(att.yaw) - PI).abs() < 1e-5,
        "yaw wrapped: {}",
        att.yaw
    );
    assert_eq!(att.yawspeed, 0.03);
    assert_eq!(att.time_boot_ms, 0, "first tick at vehicle time 0");
    let travel = m.iter().find_map(|m| match m {
        MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str() == Ok("TRAVEL") => Some(n.value),
        _ => None,
    });
    assert!((f64::from(travel.unwrap()) - 3.0 * PI).abs() < 1e-5);
    let act = m
        .iter()
        .find_map(|m| {
            if let MavMessage::ACTUATOR_OUTPUT_STATUS(a) = m {
                Some(a.clone())
            } else {
                None
            }
        })
        .unwrap();
    assert_eq!(
        (act.actuator[0], act.actuator[1], act.active),
        (2.5, 2.0, 2)
    );
    let arrays: Vec<_> = m
        .iter()
        .filter_map(|m| {
            if let MavMessage::DEBUG_FLOAT_ARRAY(a) = m {
                Some(a)
            } else {
                None
            }
        })
        .collect();
    let ids: Vec<_> = arrays.iter().take(3).map(|a| a.array_id).collect();
    assert_eq!(
        ids,
        [1, 2, 0],
        "70 weights in two arrays, then their layout"
    );
    let layout = weights::Layout::from_message(arrays[2]).expect("the layout message");
    assert_eq!(layout.counts, [26, 25, 19]);
}

// ---------------------------------------------------------------- missions

fn item(seq: u16, time: f32, elev: f32, travel: f32) -> MavMessage {
    let mut m = mission::item::tests_support::attitude(seq, time, elev, travel);
    m.target_system = 1;
    m.target_component = 1;
    MavMessage::MISSION_ITEM_INT(m)
}

fn upload(h: &mut H, items: &[MavMessage]) -> MavMissionResult {
    let out = h.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: items.len() as u16,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    let mut all = out;
    for it in items {
        all.extend(h.send(it.clone()));
    }
    // The upload ends at its first MISSION_ACK (a refused COUNT, a bad item, or success).
    msgs(&all)
        .into_iter()
        .find_map(|m| {
            if let MavMessage::MISSION_ACK(a) = m {
                Some(a.mavtype)
            } else {
                None
            }
        })
        .expect("a MISSION_ACK")
}

#[test]
fn mission_runs_on_the_vehicle_without_a_gcs() {
    let mut h = H::new();
    let items = [item(0, 2.0, 10.0, 0.0), item(1, 3.0, 5.0, 720.0)];
    assert_eq!(
        upload(&mut h, &items),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_MISSION_START, p1(0.0), 0),
        MavResult::MAV_RESULT_DENIED,
        "disarmed"
    );
    h.arm();
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_MISSION_START, p1(5.0), 0),
        MavResult::MAV_RESULT_DENIED,
        "no item 5"
    );
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_MISSION_START, p1(0.0), 0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(h.v.mode(), FlightMode::Mission);
    assert!((h.v.target().0 - 10f64.to_radians()).abs() < 1e-6);
    // No GCS heartbeats at all: the mission carries on.
    let out = h.run(6.0, false);
    let reached: Vec<u16> = msgs(&out)
        .into_iter()
        .filter_map(|m| {
            if let MavMessage::MISSION_ITEM_REACHED(r) = m {
                Some(r.seq)
            } else {
                None
            }
        })
        .collect();
    assert_eq!(reached, vec![0, 1]);
    assert!(
        (h.v.target().1 - 4.0 * PI).abs() < 1e-5,
        "multi-turn travel"
    );
    assert_eq!(h.v.mode(), FlightMode::Hold, "HOLD at the end");
    assert!(texts(&out).iter().any(|t| t.contains("mission complete")));
    assert!(
        count_id(&out, 42) >= 6,
        "MISSION_CURRENT at 1 Hz and on change"
    );
}

#[test]
fn invalid_items_keep_the_old_mission_and_a_flown_mission_is_locked() {
    let mut h = H::new();
    assert_eq!(
        upload(&mut h, &[item(0, 2.0, 10.0, 0.0)]),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    let id = h.v.missions().id();
    assert_eq!(
        upload(&mut h, &[item(0, 2.0, 0.0, 0.0), item(1, 2.0, 80.0, 0.0)]),
        MavMissionResult::MAV_MISSION_INVALID_PARAM2
    );
    assert_eq!(
        upload(&mut h, &[item(0, -1.0, 0.0, 0.0)]),
        MavMissionResult::MAV_MISSION_INVALID_PARAM1
    );
    assert_eq!(h.v.missions().id(), id);
    assert_eq!(h.v.missions().items().len(), 1);
    h.arm();
    h.mode(FlightMode::Mission);
    assert_eq!(
        upload(&mut h, &[item(0, 1.0, 0.0, 0.0)]),
        MavMissionResult::MAV_MISSION_DENIED
    );
    let out = h.send(MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    assert!(msgs(&out).iter().any(|m| matches!(m, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_DENIED)));
    assert_eq!(h.v.missions().id(), id);
}

#[test]
fn mission_download_and_set_current() {
    let mut h = H::new();
    upload(&mut h, &[item(0, 2.0, 10.0, 0.0), item(1, 2.0, 0.0, 90.0)]);
    let out = h.send(MavMessage::MISSION_REQUEST_LIST(
        MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        },
    ));
    assert!(msgs(&out).iter().any(
        |m| matches!(m, MavMessage::MISSION_COUNT(c) if c.count == 2 && c.target_system == 255)
    ));
    let out = h.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 1,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    assert!(
        msgs(&out).iter().any(
            |m| matches!(m, MavMessage::MISSION_ITEM_INT(i) if i.seq == 1 && i.param4 == 90.0)
        )
    );
    let out = h.send(MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
        seq: 1,
        target_system: 1,
        target_component: 1,
    }));
    assert!(
        msgs(&out)
            .iter()
            .any(|m| matches!(m, MavMessage::MISSION_CURRENT(c) if c.seq == 1 && c.total == 2))
    );
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT, p1(7.0), 0),
        MavResult::MAV_RESULT_DENIED
    );
    h.arm();
    assert_eq!(h.mode(FlightMode::Mission), MavResult::MAV_RESULT_ACCEPTED);
    assert!(
        (h.v.target().1 - 90f64.to_radians()).abs() < 1e-6,
        "resumed at the current item 1"
    );
}

// ---------------------------------------------------------------- failsafe and LAND

#[test]
fn gcs_loss_in_track_holds() {
    let mut h = H::tracking();
    h.run(10.0, true);
    assert_eq!(h.v.mode(), FlightMode::Track, "heartbeats keep TRACK");
    // Last heartbeat at t = 9 s; FS_GCS_TIMEOUT = 5 s.
    let out = h.run(3.5, false);
    assert_eq!(h.v.mode(), FlightMode::Track);
    assert!(texts(&out).iter().all(|t| !t.contains("failsafe")));
    let out = h.run(2.0, false);
    assert_eq!(h.v.mode(), FlightMode::Hold);
    assert!(
        texts(&out).iter().any(|t| t.starts_with("failsafe")),
        "{:?}",
        texts(&out)
    );
    let beat = msgs(&out)
        .into_iter()
        .rev()
        .find_map(|m| {
            if let MavMessage::HEARTBEAT(b) = m {
                Some(b)
            } else {
                None
            }
        })
        .unwrap();
    assert_eq!(beat.system_status, MavState::MAV_STATE_CRITICAL);
    let out = h.run(1.0, true);
    assert!(texts(&out).iter().any(|t| t.contains("regained")));
}

#[test]
fn gcs_loss_lands_when_asked_and_land_disarms() {
    let mut p = ParamStore::default();
    p.set_by_name("FS_GCS_ACTION", 4.0).unwrap();
    p.set_by_name("FS_GCS_TIMEOUT", 2.0).unwrap();
    let mut h = H::with(p);
    h.snap.angles = [0.1, 0.0, 1.0];
    h.arm();
    h.mode(FlightMode::Track);
    h.run(2.5, false);
    assert_eq!(h.v.mode(), FlightMode::Land);
    assert!((h.v.target().0 - (-26f64).to_radians()).abs() < 1e-9);
    assert_eq!(h.v.target().1, 1.0, "travel kept");
    let out = h.run(1.5, false);
    assert_eq!(h.v.mode(), FlightMode::Standby);
    assert!(texts(&out).iter().any(|t| t.contains("landed")));
    assert!(h.effects.contains(&Effect::Disarm));
}

#[test]
fn land_waits_until_still() {
    let mut h = H::new();
    h.arm();
    assert_eq!(h.mode(FlightMode::Land), MavResult::MAV_RESULT_ACCEPTED);
    h.snap.rates[0] = -0.5; // still descending
    h.run(3.0, true);
    assert_eq!(h.v.mode(), FlightMode::Land);
    h.snap.rates[0] = 0.0;
    h.run(1.2, true);
    assert_eq!(h.v.mode(), FlightMode::Standby);
}

// ---------------------------------------------------------------- signing and storage

#[test]
fn setup_signing_is_refused_while_armed_and_the_key_never_leaves() {
    let mut h = H::new();
    let key = [0xABu8; 32];
    let msg = MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
        initial_timestamp: 0,
        target_system: 1,
        target_component: 1,
        secret_key: key,
    });
    h.arm();
    let out = h.send(msg.clone());
    assert!(texts(&out)[0].contains("refused while armed"));
    assert!(!h.effects.iter().any(|e| matches!(e, Effect::SetSigning(_))));
    h.cmd(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        0,
    );
    let out = h.send(msg);
    assert!(
        h.effects
            .contains(&Effect::SetSigning(Some(SigningKey::from_bytes(key))))
    );
    let dump = format!("{out:?}");
    assert!(
        !dump.contains("171, 171, 171"),
        "key bytes in an outgoing message"
    );
    h.send(MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
        initial_timestamp: 0,
        target_system: 1,
        target_component: 1,
        secret_key: [0; 32],
    }));
    assert!(h.effects.contains(&Effect::SetSigning(None)));
}

#[test]
fn preflight_storage() {
    let mut h = H::new();
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_PREFLIGHT_STORAGE, p1(1.0), 0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(h.effects.contains(&Effect::SaveParams));
    h.send(param_set("REF_WN", 2.0));
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_PREFLIGHT_STORAGE, p1(2.0), 0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(h.v.params().gains().reference.omega_n, 5.0);
    h.arm();
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_PREFLIGHT_STORAGE,
            [2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_PREFLIGHT_STORAGE, p1(0.0), 0),
        MavResult::MAV_RESULT_DENIED
    );
}

#[path = "hostile_tests.rs"]
mod hostile;

#[test]
fn current_mode_intended_follows_the_users_arm_and_disarm_not_a_failsafe() {
    // Seen with MAVSDK's kill(): after a forced disarm in MISSION, CURRENT_MODE said STANDBY
    // with intended MISSION, as if a failsafe had taken the vehicle out of the mission.
    let mut h = H::tracking();
    assert_eq!(h.v.flight.intended, FlightMode::Track);
    let force = [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, force, 0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(h.v.flight.intended, FlightMode::Standby);
    h.arm();
    assert_eq!(h.v.flight.intended, FlightMode::Hold);
    // A failsafe leaves what the user asked for: that is how a ground station tells them apart.
    assert_eq!(h.mode(FlightMode::Track), MavResult::MAV_RESULT_ACCEPTED);
    h.v.plant_failed("test");
    assert_eq!(h.v.mode(), FlightMode::Standby);
    assert_eq!(h.v.flight.intended, FlightMode::Track);
}

#[test]
fn current_mode_intended_follows_a_mission_and_a_land_that_end_as_asked() {
    // A completed mission (HOLD) and a user's LAND that lands (STANDBY) are normal endings:
    // intended must follow, or a ground station reads them as failsafes.
    let mut h = H::new();
    let items = [item(0, 2.0, 10.0, 0.0)];
    assert_eq!(
        upload(&mut h, &items),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    h.arm();
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_MISSION_START, p1(0.0), 0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(h.v.flight.intended, FlightMode::Mission);
    h.run(3.0, true);
    assert_eq!(h.v.mode(), FlightMode::Hold);
    assert_eq!(h.v.flight.intended, FlightMode::Hold);
    assert_eq!(h.mode(FlightMode::Land), MavResult::MAV_RESULT_ACCEPTED);
    h.run(1.5, true);
    assert_eq!(h.v.mode(), FlightMode::Standby);
    assert_eq!(h.v.flight.intended, FlightMode::Standby);
}
