//! Commands read from raw payloads, and what the vehicle's state machine asks the link to send.
//!
//! The dialect cannot decode a COMMAND_LONG/COMMAND_INT whose MAV_CMD it does not define, and
//! its typed COMMAND_ACK cannot carry such an id either. MAVLink still requires an answer
//! (MAV_RESULT_UNSUPPORTED), so the command id and target are read from the raw payload here,
//! and [`Outbound::RawCommandAck`] is serialized from raw fields by the encoder.

use mavlink::MessageData;

use crate::dialect::{COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, MavMessage};

/// COMMAND_INT message id.
pub const COMMAND_INT_ID: u32 = COMMAND_INT_DATA::ID;
/// COMMAND_LONG message id.
pub const COMMAND_LONG_ID: u32 = COMMAND_LONG_DATA::ID;
/// COMMAND_ACK message id.
pub const COMMAND_ACK_ID: u32 = COMMAND_ACK_DATA::ID;
/// COMMAND_ACK CRC_EXTRA (from the message definition; checked against the dialect in tests).
pub const COMMAND_ACK_EXTRA_CRC: u8 = 143;

/// Offset of the `command` field in both COMMAND_LONG and COMMAND_INT: both start with 28 bytes
/// of 4-byte fields (seven floats, or four floats, two int32 and a float), then the uint16.
const COMMAND_OFFSET: usize = 28;

/// The addressing and id of a command, read from its raw payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawCommand {
    /// The MAV_CMD number.
    pub command: u32,
    /// Addressed system (0 = broadcast).
    pub target_system: u8,
    /// Addressed component (0 = broadcast).
    pub target_component: u8,
}

/// The command id and target of a COMMAND_LONG (76) or COMMAND_INT (75) payload.
///
/// MAVLink 2 drops trailing zero bytes from payloads, so a short payload is read as if
/// zero-padded (a missing target is 0 = broadcast, as the sender meant). `None` for other ids
/// or a payload longer than the message can be.
pub fn raw_command_id(msg_id: u32, payload: &[u8]) -> Option<RawCommand> {
    let max_len = match msg_id {
        COMMAND_LONG_ID => 33,
        COMMAND_INT_ID => 35,
        _ => return None,
    };
    if payload.len() > max_len {
        return None;
    }
    let byte = |i: usize| payload.get(i).copied().unwrap_or(0);
    Some(RawCommand {
        command: u32::from(u16::from_le_bytes([
            byte(COMMAND_OFFSET),
            byte(COMMAND_OFFSET + 1),
        ])),
        target_system: byte(COMMAND_OFFSET + 2),
        target_component: byte(COMMAND_OFFSET + 3),
    })
}

/// Something the vehicle sends.
// The typed variant is large, but values are built and consumed at once, and boxing would
// make every `Outbound::Message(..)` in the state machine allocate.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Outbound {
    /// A typed message of the dialect.
    Message(MavMessage),
    /// A COMMAND_ACK for a command id the dialect may not know (so it cannot be typed).
    RawCommandAck {
        /// The MAV_CMD number being acknowledged (must fit in 16 bits).
        command: u32,
        /// The MAV_RESULT value.
        result: u8,
        /// The system id of the command's sender.
        target_system: u8,
        /// The component id of the command's sender.
        target_component: u8,
    },
    /// A typed message with the payload byte at `offset` replaced by `value`: answers that
    /// must echo an enum value the dialect does not define (a MISSION_ACK carrying the
    /// request's undefined `mission_type`, see [`crate::enum_repair`]).
    Patched {
        /// The message, with a valid stand-in at `offset`.
        message: MavMessage,
        /// Payload offset of the byte.
        offset: u8,
        /// The byte to put there.
        value: u8,
    },
}

impl Outbound {
    /// The message id this will be sent as.
    pub fn message_id(&self) -> u32 {
        use mavlink::Message;
        match self {
            Outbound::Message(m) => m.message_id(),
            Outbound::RawCommandAck { .. } => COMMAND_ACK_ID,
            Outbound::Patched { message, .. } => message.message_id(),
        }
    }
}

/// COMMAND_ACK payload from raw fields, in wire order (command u16, result u8, progress u8,
/// result_param2 i32, target_system u8, target_component u8), not yet truncated.
/// `None` if `command` does not fit the 16-bit field.
pub fn raw_command_ack_payload(
    command: u32,
    result: u8,
    target_system: u8,
    target_component: u8,
) -> Option<[u8; 10]> {
    let command = u16::try_from(command).ok()?.to_le_bytes();
    Some([
        command[0],
        command[1],
        result,
        0, // progress: unused unless IN_PROGRESS
        0,
        0,
        0,
        0, // result_param2
        target_system,
        target_component,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dialect::{COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, MavCmd};
    use mavlink::{MavlinkVersion, Message, MessageData};

    #[test]
    fn reads_typed_commands_in_both_versions() {
        let long = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            target_system: 1,
            target_component: 1,
            param1: 1.0,
            ..Default::default()
        });
        let int = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            target_system: 7,
            target_component: 0,
            ..Default::default()
        });
        for version in [MavlinkVersion::V1, MavlinkVersion::V2] {
            let mut buf = [0u8; 255];
            let n = long.ser(version, &mut buf);
            assert_eq!(
                raw_command_id(COMMAND_LONG_ID, &buf[..n]),
                Some(RawCommand {
                    command: 400,
                    target_system: 1,
                    target_component: 1
                })
            );
            let n = int.ser(version, &mut buf);
            assert_eq!(
                raw_command_id(COMMAND_INT_ID, &buf[..n]),
                Some(RawCommand {
                    command: 176,
                    target_system: 7,
                    target_component: 0
                })
            );
        }
    }

    #[test]
    fn truncated_payload_reads_zeros() {
        // Unknown command 0xBEEF, target 0/0: MAVLink 2 strips the two zero target bytes and
        // the zero confirmation, leaving 30 bytes.
        let mut p = vec![0u8; 28];
        p.extend_from_slice(&0xBEEFu16.to_le_bytes());
        assert_eq!(
            raw_command_id(COMMAND_LONG_ID, &p),
            Some(RawCommand {
                command: 0xBEEF,
                target_system: 0,
                target_component: 0
            })
        );
        assert_eq!(
            raw_command_id(COMMAND_LONG_ID, &[0]).map(|c| c.command),
            Some(0)
        );
        assert_eq!(raw_command_id(0, &p), None);
        assert_eq!(raw_command_id(COMMAND_LONG_ID, &[0; 34]), None);
    }

    #[test]
    fn raw_ack_matches_typed_ack() {
        assert_eq!(COMMAND_ACK_DATA::EXTRA_CRC, COMMAND_ACK_EXTRA_CRC);
        assert_eq!(COMMAND_ACK_DATA::ID, COMMAND_ACK_ID);
        let typed = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            result: crate::dialect::MavResult::MAV_RESULT_DENIED,
            target_system: 255,
            target_component: 190,
            ..Default::default()
        });
        let mut buf = [0u8; 255];
        let n = typed.ser(MavlinkVersion::V2, &mut buf);
        let raw = raw_command_ack_payload(400, 2, 255, 190).expect("fits");
        assert_eq!(&buf[..n], &raw[..]);
        assert_eq!(raw_command_ack_payload(70_000, 3, 1, 1), None);
        assert_eq!(
            Outbound::RawCommandAck {
                command: 1,
                result: 3,
                target_system: 1,
                target_component: 1
            }
            .message_id(),
            77
        );
    }
}
