//! Raw fields of a MISSION_ITEM (39) or MISSION_ITEM_INT (73) the dialect cannot decode (an
//! unknown MAV_CMD or MAV_FRAME), so the vehicle can still refuse it with
//! MAV_MISSION_UNSUPPORTED instead of letting the upload time out.

// MISSION_ITEM is deprecated, and still sent by ground stations in use: it is answered.
#![allow(deprecated)]

use mavlink::MessageData;

use crate::dialect::{MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA};

/// MISSION_ITEM's message id.
pub const MISSION_ITEM_ID: u32 = MISSION_ITEM_DATA::ID;
/// MISSION_ITEM_INT's message id.
pub const MISSION_ITEM_INT_ID: u32 = MISSION_ITEM_INT_DATA::ID;
/// Both messages put seq (u16), command (u16), target system, target component, frame,
/// current, autocontinue and mission_type after seven 4-byte fields.
const SEQ_OFFSET: usize = 28;
/// The largest payload either message can have (with the mission_type extension).
const MAX_LEN: usize = 38;

/// What identifies an undecodable mission item.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawMissionItem {
    /// Item sequence number.
    pub seq: u16,
    /// The MAV_CMD number.
    pub command: u16,
    /// Addressed system.
    pub target_system: u8,
    /// Addressed component.
    pub target_component: u8,
    /// MAV_MISSION_TYPE (0 = mission when the extension is absent).
    pub mission_type: u8,
}

/// The raw fields of a MISSION_ITEM / MISSION_ITEM_INT payload (zero-padded like MAVLink 2's
/// truncated payloads); `None` for other ids or an over-long payload.
pub fn raw_mission_item(msg_id: u32, payload: &[u8]) -> Option<RawMissionItem> {
    if !matches!(msg_id, MISSION_ITEM_ID | MISSION_ITEM_INT_ID) || payload.len() > MAX_LEN {
        return None;
    }
    let byte = |i: usize| payload.get(i).copied().unwrap_or(0);
    let u16_at = |i: usize| u16::from_le_bytes([byte(i), byte(i + 1)]);
    Some(RawMissionItem {
        seq: u16_at(SEQ_OFFSET),
        command: u16_at(SEQ_OFFSET + 2),
        target_system: byte(SEQ_OFFSET + 4),
        target_component: byte(SEQ_OFFSET + 5),
        mission_type: byte(SEQ_OFFSET + 9),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dialect::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMessage, MavMissionType};
    use mavlink::Message;

    #[test]
    fn reads_the_fields_of_a_serialized_item() {
        let item = MISSION_ITEM_INT_DATA {
            seq: 7,
            command: MavCmd::MAV_CMD_NAV_DELAY,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_MISSION,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            param1: 2.0,
            ..Default::default()
        };
        let msg = MavMessage::MISSION_ITEM_INT(item);
        let mut buf = [0u8; 255];
        let n = msg.ser(mavlink::MavlinkVersion::V2, &mut buf);
        let raw = raw_mission_item(MISSION_ITEM_INT_ID, &buf[..n]).unwrap();
        assert_eq!(raw.seq, 7);
        assert_eq!(raw.command, MavCmd::MAV_CMD_NAV_DELAY as u16);
        assert_eq!(
            (raw.target_system, raw.target_component, raw.mission_type),
            (1, 1, 0)
        );
    }

    #[test]
    fn other_messages_and_long_payloads_are_not_items() {
        assert_eq!(raw_mission_item(76, &[0; 10]), None);
        assert_eq!(raw_mission_item(MISSION_ITEM_ID, &[0; 39]), None);
        let short = raw_mission_item(MISSION_ITEM_ID, &[0; 30]).unwrap();
        assert_eq!((short.seq, short.command, short.target_system), (0, 0, 0));
    }
}
