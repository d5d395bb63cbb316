//! MAVLink 2 serialization of what the vehicle sends, signed when a key is set.
//!
//! The caller supplies the sequence number (the link keeps one counter per destination) and the
//! current time (signing timestamps must track the wall clock, which only the driver reads).

use mavlink::{MavlinkVersion, Message, calculate_crc};

use crate::command::{COMMAND_ACK_EXTRA_CRC, COMMAND_ACK_ID, Outbound, raw_command_ack_payload};
use crate::dialect::MavMessage;
use crate::frame::{CRC_LEN, IFLAG_SIGNED, SIGNATURE_LEN, STX_V2, V2_HEADER_LEN};
use crate::signing::{SigningKey, signing_timestamp};

/// Why an [`Outbound`] could not be serialized.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// A raw COMMAND_ACK for a command id that does not fit COMMAND_ACK's 16-bit field.
    #[error("command id {0} does not fit COMMAND_ACK's 16-bit command field (0..=65535)")]
    CommandIdOutOfRange(u32),
}

/// Signing parameters for one frame.
#[derive(Debug, Clone, Copy)]
pub struct SignWith<'a> {
    /// The secret.
    pub key: &'a SigningKey,
    /// Our link id for this channel.
    pub link_id: u8,
    /// Signing timestamp (10 µs units since 2015-01-01).
    pub timestamp: u64,
}

/// One MAVLink 2 frame from its parts. The payload must already be truncated of trailing
/// zeros (the dialect's `ser` does that) and be at most 255 bytes (longer is cut, which only a
/// programming error could cause: no message is longer).
pub fn encode_v2_frame(
    system_id: u8,
    component_id: u8,
    sequence: u8,
    msg_id: u32,
    payload: &[u8],
    extra_crc: u8,
    sign: Option<SignWith<'_>>,
) -> Vec<u8> {
    let mut frame = Vec::with_capacity(V2_HEADER_LEN + payload.len() + CRC_LEN + SIGNATURE_LEN);
    let ids = (system_id, component_id, sequence);
    append_v2_frame(&mut frame, ids, msg_id, payload, extra_crc, sign);
    frame
}

/// [`encode_v2_frame`] appended to `out` (the link reuses one buffer for every frame);
/// `ids` are the system id, component id and sequence number.
pub fn append_v2_frame(
    out: &mut Vec<u8>,
    ids: (u8, u8, u8),
    msg_id: u32,
    payload: &[u8],
    extra_crc: u8,
    sign: Option<SignWith<'_>>,
) {
    let (system_id, component_id, sequence) = ids;
    let payload = &payload[..payload.len().min(255)];
    let id = msg_id.to_le_bytes();
    let flags = if sign.is_some() { IFLAG_SIGNED } else { 0 };
    let start = out.len();
    out.extend_from_slice(&[
        STX_V2,
        payload.len() as u8,
        flags,
        0, // compat flags
        sequence,
        system_id,
        component_id,
        id[0],
        id[1],
        id[2],
    ]);
    out.extend_from_slice(payload);
    let crc = calculate_crc(&out[start + 1..], extra_crc);
    out.extend_from_slice(&crc.to_le_bytes());
    if let Some(sign) = sign {
        out.push(sign.link_id);
        out.extend_from_slice(&sign.timestamp.to_le_bytes()[..6]);
        out.extend_from_slice(&[0; 6]);
        let value = sign.key.signature_of(&out[start..]).unwrap_or([0; 6]);
        let n = out.len();
        out[n - 6..].copy_from_slice(&value);
    }
}

/// Serializes [`Outbound`]s with the vehicle's ids.
#[derive(Debug, Clone)]
pub struct Encoder {
    system_id: u8,
    component_id: u8,
    signing: Option<(SigningKey, u8)>,
    last_timestamp: u64,
}

impl Encoder {
    /// An encoder for frames from `system_id`/`component_id`, unsigned.
    pub fn new(system_id: u8, component_id: u8) -> Encoder {
        Encoder {
            system_id,
            component_id,
            signing: None,
            last_timestamp: 0,
        }
    }

    /// Sign from now on with `key` on link `link_id`, or stop signing with `None`.
    pub fn set_signing(&mut self, key: Option<SigningKey>, link_id: u8) {
        self.signing = key.map(|k| (k, link_id));
    }

    /// The key in use, if any.
    pub fn signing_key(&self) -> Option<&SigningKey> {
        self.signing.as_ref().map(|(k, _)| k)
    }

    /// The sender system id.
    pub fn system_id(&self) -> u8 {
        self.system_id
    }

    /// The sender component id.
    pub fn component_id(&self) -> u8 {
        self.component_id
    }

    /// One MAVLink 2 frame for `out` with sequence number `sequence`. `unix_time_us` (wall
    /// clock) sets the signing timestamp, which is kept strictly rising as the spec demands even
    /// if the clock stands still or steps back.
    pub fn encode(
        &mut self,
        out: &Outbound,
        sequence: u8,
        unix_time_us: u64,
    ) -> Result<Vec<u8>, EncodeError> {
        let mut frame = Vec::with_capacity(V2_HEADER_LEN + 64 + CRC_LEN + SIGNATURE_LEN);
        self.encode_into(out, sequence, unix_time_us, &mut frame)?;
        Ok(frame)
    }

    /// [`Encoder::encode`] appended to `frame` (nothing is allocated once it has grown);
    /// on error nothing is appended.
    pub fn encode_into(
        &mut self,
        out: &Outbound,
        sequence: u8,
        unix_time_us: u64,
        frame: &mut Vec<u8>,
    ) -> Result<(), EncodeError> {
        let mut buf = [0u8; 255];
        let (msg_id, len, extra_crc) = match out {
            Outbound::Message(m) => {
                let id = m.message_id();
                (
                    id,
                    m.ser(MavlinkVersion::V2, &mut buf),
                    MavMessage::extra_crc(id),
                )
            }
            Outbound::RawCommandAck {
                command,
                result,
                target_system,
                target_component,
            } => {
                let p =
                    raw_command_ack_payload(*command, *result, *target_system, *target_component)
                        .ok_or(EncodeError::CommandIdOutOfRange(*command))?;
                buf[..p.len()].copy_from_slice(&p);
                let len = mavlink::utils::remove_trailing_zeroes(&p);
                (COMMAND_ACK_ID, len, COMMAND_ACK_EXTRA_CRC)
            }
            Outbound::Patched {
                message,
                offset,
                value,
            } => {
                let id = message.message_id();
                let n = message.ser(MavlinkVersion::V2, &mut buf);
                let p = crate::enum_repair::with_raw_byte(&buf[..n], usize::from(*offset), *value);
                let len = p.len().min(buf.len());
                buf[..len].copy_from_slice(&p[..len]);
                (id, len, MavMessage::extra_crc(id))
            }
        };
        let sign = match &self.signing {
            Some((key, link_id)) => {
                let timestamp = signing_timestamp(unix_time_us).max(self.last_timestamp + 1);
                self.last_timestamp = timestamp;
                Some(SignWith {
                    key,
                    link_id: *link_id,
                    timestamp,
                })
            }
            None => None,
        };
        let ids = (self.system_id, self.component_id, sequence);
        append_v2_frame(frame, ids, msg_id, &buf[..len], extra_crc, sign);
        Ok(())
    }
}
