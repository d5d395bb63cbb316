//! Messages that failed to decode only because one enum byte holds a value the dialect does
//! not define, where MAVLink still owes the sender an answer.
//!
//! A PARAM_SET with `param_type` 0 or 200 must still be answered with PARAM_VALUE (the
//! unchanged value), and a MISSION_COUNT / MISSION_REQUEST_LIST / MISSION_CLEAR_ALL /
//! MISSION_REQUEST(_INT) with `mission_type` 3 or 200 with a MISSION_ACK; the typed parser
//! refuses the whole message (`InvalidEnum`). Here the one byte is replaced by a valid value,
//! the message parsed, and the original byte returned beside it, so the state machine can
//! refuse it properly. Any other undecodable field still makes the message undecodable.

// MISSION_REQUEST is deprecated, and still sent by ground stations in use: it is answered.
#![allow(deprecated)]

use mavlink::{MavlinkVersion, Message, MessageData};

use crate::dialect::{
    MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_DATA,
    MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA, MavMessage, PARAM_SET_DATA,
};

/// PARAM_SET's id.
pub const PARAM_SET_ID: u32 = PARAM_SET_DATA::ID;
/// MISSION_REQUEST's id.
pub const MISSION_REQUEST_ID: u32 = MISSION_REQUEST_DATA::ID;
/// MISSION_REQUEST_LIST's id.
pub const MISSION_REQUEST_LIST_ID: u32 = MISSION_REQUEST_LIST_DATA::ID;
/// MISSION_COUNT's id.
pub const MISSION_COUNT_ID: u32 = MISSION_COUNT_DATA::ID;
/// MISSION_CLEAR_ALL's id.
pub const MISSION_CLEAR_ALL_ID: u32 = MISSION_CLEAR_ALL_DATA::ID;
/// MISSION_ACK's id.
pub const MISSION_ACK_ID: u32 = MISSION_ACK_DATA::ID;
/// MISSION_REQUEST_INT's id.
pub const MISSION_REQUEST_INT_ID: u32 = MISSION_REQUEST_INT_DATA::ID;
/// Offset of `mission_type` in MISSION_ACK's payload (after target system, component, type).
pub const MISSION_ACK_MISSION_TYPE_OFFSET: usize = 3;

/// (message id, offset of the enum byte, a valid stand-in value).
const REPAIRABLE: [(u32, usize, u8); 6] = [
    (PARAM_SET_ID, 22, 9),      // param_type → MAV_PARAM_TYPE_REAL32
    (MISSION_REQUEST_ID, 4, 0), // mission_type → MISSION
    (MISSION_REQUEST_LIST_ID, 2, 0),
    (MISSION_COUNT_ID, 4, 0),
    (MISSION_CLEAR_ALL_ID, 2, 0),
    (MISSION_REQUEST_INT_ID, 4, 0),
];

/// The message with its one bad enum byte replaced, and that byte; `None` if the message is
/// not one of the repairable ones or still does not decode.
pub fn repair_enum(
    version: MavlinkVersion,
    msg_id: u32,
    payload: &[u8],
) -> Option<(MavMessage, u8)> {
    let &(_, offset, stand_in) = REPAIRABLE.iter().find(|(id, _, _)| *id == msg_id)?;
    if payload.len() > 255 {
        return None;
    }
    let mut fixed = payload.to_vec();
    if fixed.len() <= offset {
        // MAVLink 2 trims trailing zeros: the field is there, and 0.
        fixed.resize(offset + 1, 0);
    }
    let bad = fixed[offset];
    fixed[offset] = stand_in;
    let msg = MavMessage::parse(version, msg_id, &fixed).ok()?;
    Some((msg, bad))
}

/// `payload` (a serialized message, trailing zeros trimmed) with byte `offset` set to `value`,
/// trimmed again: a typed message carrying one enum value the dialect cannot represent.
pub fn with_raw_byte(payload: &[u8], offset: usize, value: u8) -> Vec<u8> {
    let mut p = payload.to_vec();
    if p.len() <= offset {
        p.resize(offset + 1, 0);
    }
    p[offset] = value;
    let len = mavlink::utils::remove_trailing_zeroes(&p);
    p.truncate(len);
    p
}

#[cfg(test)]
#[allow(deprecated)] // MISSION_REQUEST is still sent by ground stations in use
mod tests {
    use super::*;
    use crate::dialect::*;

    fn ser(m: &MavMessage) -> Vec<u8> {
        let mut buf = [0u8; 255];
        let n = m.ser(MavlinkVersion::V2, &mut buf);
        buf[..n].to_vec()
    }

    #[test]
    fn offsets_match_the_dialect() {
        let fence = MavMissionType::MAV_MISSION_TYPE_FENCE;
        let msgs = [
            MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_type: MavParamType::MAV_PARAM_TYPE_REAL64,
                ..Default::default()
            }),
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                mission_type: fence,
                ..Default::default()
            }),
            MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                mission_type: fence,
                ..Default::default()
            }),
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                mission_type: fence,
                ..Default::default()
            }),
            MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                mission_type: fence,
                ..Default::default()
            }),
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                mission_type: fence,
                ..Default::default()
            }),
        ];
        for (m, (id, offset, _)) in msgs.iter().zip(REPAIRABLE) {
            assert_eq!(m.message_id(), id);
            let p = ser(m);
            let want = if id == PARAM_SET_ID { 10 } else { 1 };
            assert_eq!(p[offset], want, "{m:?}");
            // Now an undefined value there: repaired, and the byte reported.
            let bad = with_raw_byte(&p, offset, 200);
            assert!(MavMessage::parse(MavlinkVersion::V2, id, &bad).is_err());
            let (fixed, value) = repair_enum(MavlinkVersion::V2, id, &bad).expect("repaired");
            assert_eq!(value, 200);
            assert_eq!(fixed.message_id(), id);
        }
        let ack = ser(&MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            mission_type: fence,
            ..Default::default()
        }));
        assert_eq!(ack[MISSION_ACK_MISSION_TYPE_OFFSET], 1);
    }

    #[test]
    fn param_type_zero_trimmed_away_is_found() {
        // param_type 0 is the last byte: MAVLink 2 trims it, leaving 22 bytes.
        let p = ser(&MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 1.0,
            target_system: 1,
            param_id: (*b"REF_WN\0\0\0\0\0\0\0\0\0\0").into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            ..Default::default()
        }));
        let zero = with_raw_byte(&p, 22, 0);
        assert_eq!(zero.len(), 12, "trimmed to the end of the name");
        let (m, value) = repair_enum(MavlinkVersion::V2, PARAM_SET_ID, &zero).expect("repaired");
        assert_eq!(value, 0);
        assert!(matches!(m, MavMessage::PARAM_SET(s) if s.param_value == 1.0));
        assert!(repair_enum(MavlinkVersion::V2, 0, &zero).is_none());
    }

    #[test]
    fn a_patched_mission_ack_carries_the_raw_mission_type_on_the_wire() {
        let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 190,
            mavtype: MavMissionResult::MAV_MISSION_UNSUPPORTED,
            ..Default::default()
        });
        let out = crate::Outbound::Patched {
            message: ack,
            offset: MISSION_ACK_MISSION_TYPE_OFFSET as u8,
            value: 200,
        };
        assert_eq!(out.message_id(), MISSION_ACK_ID);
        let bytes = crate::Encoder::new(1, 1)
            .encode(&out, 0, 0)
            .expect("encodes");
        let frames = crate::frame::parse_datagram(&bytes);
        let [Ok(f)] = &frames[..] else {
            panic!("{frames:?}")
        };
        assert!(f.crc_checked);
        assert_eq!(f.payload()[MISSION_ACK_MISSION_TYPE_OFFSET], 200);
        assert_eq!(
            f.payload()[2],
            MavMissionResult::MAV_MISSION_UNSUPPORTED as u8
        );
    }
}
