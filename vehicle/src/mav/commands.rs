//! COMMAND_LONG / COMMAND_INT: exactly one COMMAND_ACK for every command frame, and every
//! command carried out at most once however often it is retried.
//!
//! A ground station that misses our ACK sends the command again with `confirmation` bumped.
//! A state-changing command from the same (system, component) with the same parameters
//! within [`RETRY_WINDOW`] s of an accepted one, and with no mode change since, is such a
//! retry: it is answered ACCEPTED again and not executed again. Queries (REQUEST_MESSAGE,
//! GET_MESSAGE_INTERVAL, …) are harmless to repeat and always run.
//!
//! Unknown commands, including ids the dialect cannot decode, are answered
//! MAV_RESULT_UNSUPPORTED.

// Legacy messages and commands (SET_MODE, MISSION_ITEM, ...) are still sent by ground
// stations in use; answering them is the point, so their deprecation is not a warning here.
#![allow(deprecated)]

use super::flight::{FORCE_DISARM, Refusal};
use super::mission::Sender;
use super::streams::{IntervalRequest, SetError};
use super::{Effect, Persistence, ProtocolMachine, Snapshot, telemetry};
use heli_protocol::dialect::{
    COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, MESSAGE_INTERVAL_DATA, MavCmd,
    MavModeFlag, MavResult, MavSeverity,
};
use heli_protocol::{FlightMode, MavMessage, Outbound};
use std::collections::VecDeque;

/// Seconds (vehicle clock) within which a repeat of a state-changing command is a retry.
pub const RETRY_WINDOW: f64 = 3.0;
/// Commands remembered for de-duplication.
const CACHE_LEN: usize = 32;

/// MAV_STANDARD_MODE numbers the vehicle maps onto its own modes.
const STANDARD_MISSION: f32 = 6.0;
const STANDARD_LAND: f32 = 7.0;

/// A command's fields, from either message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Which command.
    pub command: MavCmd,
    /// param1…param7 (COMMAND_INT's x, y as numbers, z as param7).
    pub params: [f32; 7],
    /// Retry counter (0 for COMMAND_INT, which has none).
    pub confirmation: u8,
}

impl Command {
    /// From COMMAND_LONG.
    pub fn from_long(m: &COMMAND_LONG_DATA) -> Self {
        Self {
            command: m.command,
            params: [
                m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7,
            ],
            confirmation: m.confirmation,
        }
    }

    /// From COMMAND_INT.
    pub fn from_int(m: &COMMAND_INT_DATA) -> Self {
        Self {
            command: m.command,
            params: [
                m.param1, m.param2, m.param3, m.param4, m.x as f32, m.y as f32, m.z,
            ],
            confirmation: 0,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Entry {
    system: u8,
    component: u8,
    command: u32,
    params: [u32; 7],
    confirmation: u8,
    result: MavResult,
    at: f64,
    epoch: u64,
}

/// Recently executed state-changing commands.
#[derive(Debug, Default)]
pub struct CommandCache {
    entries: VecDeque<Entry>,
}

fn bits(p: &[f32; 7]) -> [u32; 7] {
    p.map(f32::to_bits)
}

impl CommandCache {
    fn retry_of(&self, from: &Sender, c: &Command, now: f64, epoch: u64) -> Option<MavResult> {
        let p = bits(&c.params);
        self.entries
            .iter()
            .rev()
            .find(|e| {
                e.system == from.system
                    && e.component == from.component
                    && e.command == c.command as u32
            })
            .filter(|e| {
                e.params == p
                    && e.epoch == epoch
                    && now - e.at <= RETRY_WINDOW
                    && c.confirmation >= e.confirmation
            })
            .map(|e| e.result)
    }

    fn remember(&mut self, from: &Sender, c: &Command, result: MavResult, now: f64, epoch: u64) {
        if self.entries.len() >= CACHE_LEN {
            self.entries.pop_front();
        }
        self.entries.push_back(Entry {
            system: from.system,
            component: from.component,
            command: c.command as u32,
            params: bits(&c.params),
            confirmation: c.confirmation,
            result,
            at: now,
            epoch,
        });
    }
}

/// Whether repeating the command would change something (so retries must not re-run it).
fn changes_state(c: MavCmd) -> bool {
    use MavCmd::*;
    matches!(
        c,
        MAV_CMD_COMPONENT_ARM_DISARM
            | MAV_CMD_DO_SET_MODE
            | MAV_CMD_DO_SET_STANDARD_MODE
            | MAV_CMD_NAV_LAND
            | MAV_CMD_MISSION_START
            | MAV_CMD_DO_SET_MISSION_CURRENT
            | MAV_CMD_PREFLIGHT_STORAGE
    )
}

/// A whole number in 0..=65535 from a float parameter.
fn as_u16(v: f32) -> Option<u16> {
    ((0.0..=65535.0).contains(&v) && v.fract() == 0.0).then_some(v as u16)
}

impl ProtocolMachine {
    /// A command addressed to us. Sends exactly one COMMAND_ACK.
    pub(super) fn command(&mut self, from: Sender, c: Command, snap: &Snapshot) {
        let dedupe = changes_state(c.command);
        let epoch = self.flight.epoch;
        if dedupe && let Some(result) = self.commands.retry_of(&from, &c, self.now, epoch) {
            self.ack(&from, c.command, result);
            return;
        }
        let mut after = Vec::new();
        let result = match self.execute(&from, &c, snap, &mut after) {
            Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
            Err((result, text)) => {
                if !text.is_empty() {
                    self.warn(&text);
                }
                result
            }
        };
        if dedupe && result == MavResult::MAV_RESULT_ACCEPTED {
            // Remember under the epoch the command itself produced, so its own mode change
            // does not make its retries look new. Refusals are not remembered: nothing was
            // done, so a retry is simply tried again.
            self.commands
                .remember(&from, &c, result, self.now, self.flight.epoch);
        }
        self.ack(&from, c.command, result);
        for m in after {
            self.send_to(from.peer, m);
        }
    }

    fn ack(&mut self, to: &Sender, command: MavCmd, result: MavResult) {
        self.send_to(
            to.peer,
            MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                command,
                result,
                progress: 0,
                result_param2: 0,
                target_system: to.system,
                target_component: to.component,
            }),
        );
    }

    /// A COMMAND_LONG/INT whose id the dialect does not know.
    pub(super) fn unknown_command(&mut self, from: Sender, command: u32) {
        self.out.push((
            crate::link::Destination::Peer(from.peer),
            Outbound::RawCommandAck {
                command,
                result: MavResult::MAV_RESULT_UNSUPPORTED as u8,
                target_system: from.system,
                target_component: from.component,
            },
        ));
    }

    /// Carry the command out; `after` collects messages to send after the ACK.
    fn execute(
        &mut self,
        from: &Sender,
        c: &Command,
        snap: &Snapshot,
        after: &mut Vec<MavMessage>,
    ) -> Result<(), Refusal> {
        use MavCmd::*;
        let p = c.params;
        let denied = |t: String| (MavResult::MAV_RESULT_DENIED, t);
        match c.command {
            MAV_CMD_COMPONENT_ARM_DISARM => match p[0] {
                1.0 => self.arm(snap),
                0.0 => self.disarm(p[1] == FORCE_DISARM),
                v => Err(denied(format!("ARM_DISARM: param1 {v} is not 0 or 1"))),
            },
            MAV_CMD_DO_SET_MODE => {
                let flags = p[0];
                let custom = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits();
                if !(flags.is_finite() && flags >= 0.0 && (flags as u32) & u32::from(custom) != 0) {
                    return Err(denied(
                        "DO_SET_MODE: needs CUSTOM_MODE_ENABLED in param1".into(),
                    ));
                }
                // Our modes have no sub-modes: PX4's (main 4, sub 4) from MAVSDK's hold() is
                // not our mode 4 (LAND), it is a mode we do not have.
                if p[2] != 0.0 {
                    return Err(denied(format!(
                        "DO_SET_MODE: mode {} sub-mode {} does not exist",
                        p[1], p[2]
                    )));
                }
                let mode = as_u16(p[1]).and_then(|m| FlightMode::from_custom_mode(u32::from(m)));
                match mode {
                    Some(m) => self.request_mode(m, snap),
                    None => Err(denied(format!("DO_SET_MODE: unknown mode {}", p[1]))),
                }
            }
            // As ground stations send a "Land" button; the position parameters mean nothing
            // to a helicopter on a stand.
            MAV_CMD_NAV_LAND => self.request_mode(FlightMode::Land, snap),
            MAV_CMD_DO_SET_STANDARD_MODE => match p[0] {
                v if v == STANDARD_MISSION => self.request_mode(FlightMode::Mission, snap),
                v if v == STANDARD_LAND => self.request_mode(FlightMode::Land, snap),
                v => Err(denied(format!("standard mode {v} not available"))),
            },
            MAV_CMD_MISSION_START => {
                let first = as_u16(p[0])
                    .ok_or_else(|| denied(format!("MISSION_START: bad item {}", p[0])))?;
                self.start_mission(first, snap)
            }
            MAV_CMD_DO_SET_MISSION_CURRENT => {
                let seq = as_u16(p[0])
                    .ok_or_else(|| denied(format!("SET_MISSION_CURRENT: bad item {}", p[0])))?;
                self.set_mission_current(seq, snap).map_err(denied)
            }
            MAV_CMD_SET_MESSAGE_INTERVAL => {
                let msg = as_u16(p[0]).map(u32::from);
                let req = IntervalRequest::from_param(p[1]);
                match (msg, req) {
                    // HEARTBEAT is how every ground station knows we are alive.
                    (Some(super::streams::id::HEARTBEAT), Some(r))
                        if r != IntervalRequest::Default =>
                    {
                        Err(denied("HEARTBEAT stays at 1 Hz".into()))
                    }
                    (Some(m), Some(r)) => match self.streams.set_for(from.peer, m, r, self.now) {
                        Ok(()) => Ok(()),
                        Err(SetError::NotAStream) => {
                            Err(denied(format!("message {m} cannot be streamed")))
                        }
                        Err(SetError::Full) => Err((
                            MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
                            "too many message intervals set".into(),
                        )),
                    },
                    _ => Err(denied(format!(
                        "SET_MESSAGE_INTERVAL: bad {} / {}",
                        p[0], p[1]
                    ))),
                }
            }
            MAV_CMD_GET_MESSAGE_INTERVAL => {
                let msg = as_u16(p[0])
                    .ok_or_else(|| denied(format!("GET_MESSAGE_INTERVAL: bad id {}", p[0])))?;
                after.push(MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                    interval_us: self.streams.interval_us_for(from.peer, u32::from(msg)),
                    message_id: msg,
                }));
                Ok(())
            }
            MAV_CMD_REQUEST_MESSAGE => {
                let msg = as_u16(p[0])
                    .ok_or_else(|| denied(format!("REQUEST_MESSAGE: bad id {}", p[0])))?;
                if u32::from(msg) == telemetry::AVAILABLE_MODES
                    && as_u16(p[1]).is_none_or(|i| usize::from(i) > FlightMode::all().len())
                {
                    return Err(denied(format!(
                        "AVAILABLE_MODES: index {} is not 0 (all) or 1..{}",
                        p[1],
                        FlightMode::all().len()
                    )));
                }
                let msgs = self.on_request(u32::from(msg), p[1], snap);
                if msgs.is_empty() {
                    return Err(denied(format!("REQUEST_MESSAGE: {msg} not available")));
                }
                after.extend(msgs);
                Ok(())
            }
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                after.push(telemetry::autopilot_version(&self.id));
                Ok(())
            }
            MAV_CMD_REQUEST_PROTOCOL_VERSION => {
                after.push(telemetry::protocol_version());
                Ok(())
            }
            MAV_CMD_PREFLIGHT_STORAGE => self.preflight_storage(p[0]),
            MAV_CMD_GET_HOME_POSITION => Err((MavResult::MAV_RESULT_UNSUPPORTED, String::new())),
            other => {
                let _ = from;
                Err((
                    MavResult::MAV_RESULT_UNSUPPORTED,
                    format!("command {} unsupported", other as u32),
                ))
            }
        }
    }

    /// Messages REQUEST_MESSAGE can ask for; empty for ids we cannot send.
    fn on_request(&mut self, msg: u32, p2: f32, snap: &Snapshot) -> Vec<MavMessage> {
        match msg {
            telemetry::AUTOPILOT_VERSION => vec![telemetry::autopilot_version(&self.id)],
            telemetry::PROTOCOL_VERSION => vec![telemetry::protocol_version()],
            super::ftp::COMPONENT_METADATA => vec![self.component_metadata()],
            super::ftp::COMPONENT_INFORMATION => vec![self.component_information()],
            telemetry::AVAILABLE_MODES => {
                let index = as_u16(p2).unwrap_or(0);
                telemetry::available_modes(index)
            }
            m => self.stream_message(m, snap),
        }
    }

    fn preflight_storage(&mut self, action: f32) -> Result<(), Refusal> {
        let denied = |t: &str| (MavResult::MAV_RESULT_DENIED, t.to_string());
        match action {
            1.0 => match &self.persistence {
                Persistence::File => {
                    self.effects.push(Effect::SaveParams);
                    Ok(())
                }
                Persistence::None => Err(denied("PREFLIGHT_STORAGE: no --params file")),
                Persistence::Unusable(why) => Err((
                    MavResult::MAV_RESULT_FAILED,
                    format!("PREFLIGHT_STORAGE: {why}"),
                )),
            },
            2.0 => {
                if self.armed() {
                    return Err(denied("PREFLIGHT_STORAGE reset refused: armed"));
                }
                self.params.reset();
                self.params_all_changed();
                if self.persistence == Persistence::File {
                    self.effects.push(Effect::SaveParams);
                }
                self.tell(
                    MavSeverity::MAV_SEVERITY_NOTICE,
                    "parameters reset to defaults",
                );
                Ok(())
            }
            0.0 => Err(denied("PREFLIGHT_STORAGE read: params load at start")),
            v => Err(denied(&format!("PREFLIGHT_STORAGE: param1 {v} unknown"))),
        }
    }
}
