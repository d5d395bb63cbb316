//! Entry points of the state machine: [`ProtocolMachine::handle`] for each received message and
//! [`ProtocolMachine::tick`] once per control period.
//!
//! Addressing: a message with a target system other than ours (and not 0 = broadcast), or a
//! target component other than ours (and not 0), is ignored, as are our own echoes and
//! frames from system id 0 (the broadcast address is nobody's identity: answering it would
//! address the reply to everyone).
//!
//! Under signing only an authenticated HEARTBEAT counts as "the ground station is alive":
//! HEARTBEAT is accepted unsigned (it cannot command anything), but a stranger's unsigned
//! heartbeats must not keep the GCS-loss failsafe from firing (issue 10, item 2).

// Legacy messages and commands (SET_MODE, MISSION_ITEM, ...) are still sent by ground
// stations in use; answering them is the point, so their deprecation is not a warning here.
#![allow(deprecated)]

use super::commands::Command;
use super::mission::item::{self, Envelope};
use super::mission::{MissionChange, Replies, Sender};
use super::{Effect, ProtocolMachine, Snapshot};
use crate::link::{Destination, Inbound, InboundMessage};
use heli_protocol::dialect::{
    MISSION_ACK_DATA, MavMissionResult, MavMissionType, MavModeFlag, MavResult, MavSeverity,
    MavType, SET_MODE_DATA, TIMESYNC_DATA,
};
use heli_protocol::enum_repair::MISSION_ACK_MISSION_TYPE_OFFSET;
use heli_protocol::mavlink::{Message, MessageData};
use heli_protocol::{FlightMode, MavMessage, Outbound, SigningKey};

/// SET_MODE has no COMMAND id; its ACK carries the message id, as ArduPilot does.
const SET_MODE_ACK_ID: u32 = SET_MODE_DATA::ID;

impl ProtocolMachine {
    /// One received message at vehicle time `now`. Returns what to send.
    pub fn handle(
        &mut self,
        inbound: &Inbound,
        now: f64,
        snap: &Snapshot,
    ) -> Vec<(Destination, Outbound)> {
        self.now = now;
        let from = Sender {
            peer: inbound.peer,
            system: inbound.header.system_id as u8,
            component: inbound.header.component_id,
        };
        if inbound.header.system_id == u32::from(self.id.system_id)
            && from.component == self.id.component_id
            || inbound.header.system_id == 0
        {
            return Vec::new();
        }
        self.reply_to = Some(inbound.peer);
        let authenticated = inbound.signed || !self.signing;
        match &inbound.message {
            InboundMessage::UnknownCommand {
                command,
                target_system,
                target_component,
            } => {
                if self.addressed(Some(*target_system), Some(*target_component)) {
                    self.unknown_command(from, *command);
                }
            }
            InboundMessage::UndecodableMissionItem {
                seq, mission_type, ..
            } => {
                let r = self.missions.undecodable_item(from, *seq, *mission_type);
                self.mission_replies((r, MissionChange::None));
            }
            InboundMessage::InvalidEnum { message, value } => {
                if self.addressed(message.target_system_id(), message.target_component_id()) {
                    self.invalid_enum(from, message, *value);
                }
            }
            // Only the ground-station role delivers these.
            InboundMessage::Undecoded { .. } => {}
            InboundMessage::Known(msg) => {
                if self.addressed(msg.target_system_id(), msg.target_component_id()) {
                    self.message(from, msg, authenticated, snap);
                }
            }
        }
        self.reply_to = None;
        self.take_out()
    }

    fn addressed(&self, system: Option<u8>, component: Option<u8>) -> bool {
        let sys_ok = system.is_none_or(|s| s == 0 || s == self.id.system_id);
        let comp_ok = component.is_none_or(|c| c == 0 || c == self.id.component_id);
        sys_ok && comp_ok
    }

    fn envelope(&self) -> Envelope {
        let s = self.params.settings();
        Envelope {
            elevation_min: s.elevation_min,
            elevation_max: s.elevation_max,
            travel_max: s.travel_max,
        }
    }

    fn mission_replies(&mut self, (replies, change): (Replies, MissionChange)) {
        for (peer, m) in replies {
            self.send_to(peer, m);
        }
        match change {
            MissionChange::None => {}
            MissionChange::Replaced => {
                self.runner.reset();
                let n = self.missions.items().len();
                self.tell(
                    MavSeverity::MAV_SEVERITY_INFO,
                    &format!("mission of {n} items stored"),
                );
                self.streams
                    .trigger(super::streams::id::MISSION_CURRENT, self.now);
            }
            MissionChange::Cleared => {
                self.runner.reset();
                self.tell(MavSeverity::MAV_SEVERITY_INFO, "mission cleared");
                self.streams
                    .trigger(super::streams::id::MISSION_CURRENT, self.now);
            }
        }
    }

    /// Set the current mission item (MISSION_SET_CURRENT, DO_SET_MISSION_CURRENT).
    pub(super) fn set_mission_current(&mut self, seq: u16, snap: &Snapshot) -> Result<(), String> {
        let n = self.missions.items().len();
        match self
            .runner
            .set_current(self.missions.items(), seq, self.now)
        {
            Some(ev) => {
                self.run_events(ev, snap);
                Ok(())
            }
            None => Err(format!("mission item {seq} does not exist ({n} items)")),
        }
    }

    fn message(&mut self, from: Sender, msg: &MavMessage, authenticated: bool, snap: &Snapshot) {
        let locked = self.flight.mode == FlightMode::Mission;
        match msg {
            MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_GCS && authenticated => {
                self.gcs_heartbeat()
            }
            MavMessage::COMMAND_LONG(c) => self.command(from, Command::from_long(c), snap),
            MavMessage::COMMAND_INT(c) => self.command(from, Command::from_int(c), snap),
            MavMessage::SET_MODE(m) => {
                let result = if !m
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
                {
                    self.warn("SET_MODE refused: needs CUSTOM_MODE_ENABLED");
                    MavResult::MAV_RESULT_DENIED
                } else {
                    match FlightMode::from_custom_mode(m.custom_mode) {
                        None => {
                            self.warn(&format!("SET_MODE: unknown mode {}", m.custom_mode));
                            MavResult::MAV_RESULT_DENIED
                        }
                        Some(mode) => match self.request_mode(mode, snap) {
                            Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
                            Err((r, text)) => {
                                self.warn(&text);
                                r
                            }
                        },
                    }
                };
                self.out.push((
                    Destination::Peer(from.peer),
                    Outbound::RawCommandAck {
                        command: SET_MODE_ACK_ID,
                        result: result as u8,
                        target_system: from.system,
                        target_component: from.component,
                    },
                ));
            }
            MavMessage::PARAM_REQUEST_LIST(_) => self.param_list(from),
            MavMessage::PARAM_REQUEST_READ(m) => self.param_read(from, m),
            MavMessage::PARAM_SET(m) => self.param_set(m),
            MavMessage::SET_ATTITUDE_TARGET(m) => self.setpoint(m, snap),
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                let reply = TIMESYNC_DATA {
                    tc1: (self.now * 1e9).round() as i64,
                    ts1: t.ts1,
                    target_system: from.system,
                    target_component: from.component,
                };
                self.send_to(from.peer, MavMessage::TIMESYNC(reply));
            }
            MavMessage::MISSION_COUNT(m) => {
                let r = self.missions.count(from, m, locked, self.now);
                self.mission_replies(r);
            }
            MavMessage::MISSION_ITEM_INT(m) => {
                let env = self.envelope();
                let r = self.missions.item(from, m, false, &env, self.now);
                self.mission_replies(r);
            }
            MavMessage::MISSION_ITEM(m) => {
                let env = self.envelope();
                let r = self
                    .missions
                    .item(from, &item::from_legacy(m), true, &env, self.now);
                self.mission_replies(r);
            }
            MavMessage::MISSION_REQUEST_LIST(m) => {
                let r = self.missions.request_list(from, m.mission_type);
                self.mission_replies((r, MissionChange::None));
            }
            MavMessage::MISSION_REQUEST_INT(m) => {
                let r = self
                    .missions
                    .request_item(from, m.seq, m.mission_type, false);
                self.mission_replies((r, MissionChange::None));
            }
            MavMessage::MISSION_REQUEST(m) => {
                let r = self
                    .missions
                    .request_item(from, m.seq, m.mission_type, true);
                self.mission_replies((r, MissionChange::None));
            }
            MavMessage::MISSION_CLEAR_ALL(m) => {
                let r = self.missions.clear(from, m.mission_type, locked);
                self.mission_replies(r);
            }
            MavMessage::MISSION_SET_CURRENT(m) => {
                if let Err(text) = self.set_mission_current(m.seq, snap) {
                    self.warn(&text);
                }
                // Answered with MISSION_CURRENT either way (the protocol has no ACK here).
                let cur = self.stream_message(super::streams::id::MISSION_CURRENT, snap);
                self.send_all(cur);
            }
            MavMessage::SETUP_SIGNING(s) => self.setup_signing(s.secret_key),
            MavMessage::FILE_TRANSFER_PROTOCOL(m) => self.ftp_request(from, m),
            _ => {}
        }
    }

    /// A PARAM_SET or mission request with an undefined `param_type` / `mission_type`:
    /// the set is refused with the unchanged value; the mission request gets
    /// MAV_MISSION_UNSUPPORTED carrying the type it asked for.
    fn invalid_enum(&mut self, from: Sender, msg: &MavMessage, value: u8) {
        if let MavMessage::PARAM_SET(m) = msg {
            self.param_set_checked(m, Some(value));
            return;
        }
        self.warn(&format!("mission_type {value} unknown"));
        let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: from.system,
            target_component: from.component,
            mavtype: MavMissionResult::MAV_MISSION_UNSUPPORTED,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        });
        self.out.push((
            Destination::Peer(from.peer),
            Outbound::Patched {
                message: ack,
                offset: MISSION_ACK_MISSION_TYPE_OFFSET as u8,
                value,
            },
        ));
    }

    /// SETUP_SIGNING: refused while armed; an all-zero key turns signing off. The key is
    /// never put in any message or log.
    fn setup_signing(&mut self, key: [u8; 32]) {
        if self.armed() {
            self.warn("SETUP_SIGNING refused while armed");
            return;
        }
        let key = SigningKey::from_bytes(key);
        self.signing = !key.is_zero();
        if key.is_zero() {
            self.effects.push(Effect::SetSigning(None));
            self.tell(MavSeverity::MAV_SEVERITY_NOTICE, "signing disabled");
        } else {
            self.effects.push(Effect::SetSigning(Some(key)));
            self.tell(MavSeverity::MAV_SEVERITY_NOTICE, "signing key set");
        }
    }

    /// Once per control period at vehicle time `now`: modes, failsafe, mission, protocol
    /// timeouts and the telemetry streams. Returns what to send.
    pub fn tick(&mut self, now: f64, snap: &Snapshot) -> Vec<(Destination, Outbound)> {
        self.tick_heard(now, snap, true)
    }

    /// [`Self::tick`] told whether anyone would receive the telemetry streams: with `heard`
    /// false (no ground station to send to) the streams advance on their schedule exactly
    /// as they do when sent, but their messages are not built (they would go nowhere).
    /// Everything else (STATUSTEXT, mission replies, the failsafe) is unchanged.
    pub fn tick_heard(
        &mut self,
        now: f64,
        snap: &Snapshot,
        heard: bool,
    ) -> Vec<(Destination, Outbound)> {
        self.now = now;
        self.flight_tick(snap);
        let r = self.missions.tick(now);
        self.mission_replies((r, MissionChange::None));
        if heard {
            for (dest, msg) in self.streams.due_to(now) {
                for m in self.stream_message(msg, snap) {
                    self.out.push((dest.clone(), Outbound::Message(m)));
                }
            }
        } else {
            self.streams.skip_due(now);
        }
        self.take_out()
    }

    /// Whether stream `msg` goes out at the next [`Self::tick`] at `now` (to anyone).
    pub fn stream_due(&self, msg: u32, now: f64) -> bool {
        self.streams.is_due(msg, now)
    }
}
