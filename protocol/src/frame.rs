//! Sans-IO framing: every MAVLink 1 and 2 frame in one UDP datagram, parsed on its own.
//!
//! A UDP datagram is a message, not a slice of a byte stream: a datagram that ends in junk or
//! half a frame must not hold back frames that arrive in the next one (the `mavlink` crate's own
//! connections do exactly that). So [`parse_datagram`] looks at one datagram, returns everything
//! it can recognise in it and keeps nothing.
//!
//! Recognition: a frame starts at an STX byte (0xFE for MAVLink 1, 0xFD for MAVLink 2) and is
//! accepted only if its CRC (with the message's CRC_EXTRA) matches. After anything that is not a
//! frame the scan moves on by one byte, so a valid frame behind junk is still found. Each
//! maximal run of skipped bytes is reported once, as one [`FrameError`].
//!
//! A frame whose id the dialect does not know cannot have its CRC checked (CRC_EXTRA is per
//! message). It is still returned (with [`DecodeError::UnknownMessage`] and
//! `crc_checked: false`) unless a CRC-valid known frame starts inside its span, in which case
//! the "unknown frame" was junk that happened to contain an STX byte.

use mavlink::{MavHeader, MavlinkVersion, Message, calculate_crc};

use crate::dialect::MavMessage;

/// MAVLink 1 start byte.
pub const STX_V1: u8 = 0xFE;
/// MAVLink 2 start byte.
pub const STX_V2: u8 = 0xFD;
/// MAVLink 2 incompatibility flag: the frame carries a 13-byte signature.
pub const IFLAG_SIGNED: u8 = 0x01;
/// Bytes before the payload in a MAVLink 1 frame (STX included).
pub const V1_HEADER_LEN: usize = 6;
/// Bytes before the payload in a MAVLink 2 frame (STX included).
pub const V2_HEADER_LEN: usize = 10;
/// CRC bytes after the payload.
pub const CRC_LEN: usize = 2;
/// Signature bytes after the CRC of a signed MAVLink 2 frame: link id, 6-byte timestamp, 6-byte
/// signature.
pub const SIGNATURE_LEN: usize = 13;

/// Why a CRC-valid frame's payload did not become a typed message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The dialect has no message with this id (so its CRC could not be checked either).
    #[error("message id {id} is not in the ardupilotmega dialect")]
    UnknownMessage {
        /// The message id in the frame.
        id: u32,
    },
    /// A field holds an enum value the dialect does not define (e.g. an unknown MAV_CMD).
    #[error("message id {id}: value {value} is not a known {enum_type}")]
    InvalidEnum {
        /// The message id in the frame.
        id: u32,
        /// The dialect's name of the enum.
        enum_type: &'static str,
        /// The value found.
        value: u64,
    },
    /// The payload length is impossible for the message: longer than the message (MAVLink 2
    /// may only trim trailing zeros, never add bytes), or a MAVLink 1 payload that is not
    /// exactly the message's length (MAVLink 1 never trims). The `mavlink` crate would
    /// zero-pad or ignore the difference and decode it anyway.
    #[error("message id {id}: payload of {len} bytes, expected {expected}")]
    BadLength {
        /// The message id in the frame.
        id: u32,
        /// Payload bytes received.
        len: usize,
        /// What the message allows.
        expected: String,
    },
    /// Any other decoding failure reported by the `mavlink` crate.
    #[error("message id {id} does not decode: {reason}")]
    Invalid {
        /// The message id in the frame.
        id: u32,
        /// The crate's description.
        reason: String,
    },
}

/// Bytes in a datagram that were not a frame. Each variant covers one maximal run of skipped
/// bytes (`offset` into the datagram, `len` bytes); the variant says what the run started with.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// Bytes that do not start a frame.
    #[error("{len} byte(s) of garbage at offset {offset}")]
    Garbage {
        /// Start of the run in the datagram.
        offset: usize,
        /// Length of the run.
        len: usize,
    },
    /// A frame start whose declared length runs past the end of the datagram.
    #[error(
        "truncated frame at offset {offset}: needs {needed} bytes, datagram has {available} ({len} byte(s) skipped)"
    )]
    Truncated {
        /// Start of the run in the datagram.
        offset: usize,
        /// Length of the run.
        len: usize,
        /// Bytes the frame header asks for.
        needed: usize,
        /// Bytes left in the datagram from `offset`.
        available: usize,
    },
    /// A frame of a known message whose CRC does not match.
    #[error("bad CRC for message id {msg_id} at offset {offset} ({len} byte(s) skipped)")]
    BadCrc {
        /// Start of the run in the datagram.
        offset: usize,
        /// Length of the run.
        len: usize,
        /// The message id in the rejected frame.
        msg_id: u32,
    },
    /// A CRC-valid MAVLink 2 frame with incompatibility flags we do not implement; the spec says
    /// to drop it.
    #[error("frame at offset {offset} has unsupported incompatibility flags 0x{flags:02x}")]
    UnsupportedFlags {
        /// Start of the frame in the datagram.
        offset: usize,
        /// Length of the frame.
        len: usize,
        /// The incompatibility flags found.
        flags: u8,
    },
}

/// The signature trailer of a signed MAVLink 2 frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signature {
    /// The sender's link id (one logical stream per link, system and component).
    pub link_id: u8,
    /// 48-bit timestamp in 10 µs units since 2015-01-01 00:00 UTC.
    pub timestamp: u64,
    /// First 6 bytes of SHA-256(key ‖ frame up to and including the timestamp).
    pub value: [u8; 6],
}

/// One frame found in a datagram.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// MAVLink 1 or 2.
    pub version: MavlinkVersion,
    /// Sender ids and sequence number.
    pub header: MavHeader,
    /// The message id (≤ 255 for MAVLink 1).
    pub msg_id: u32,
    /// The typed message, or why the payload did not decode. The raw payload is always in
    /// [`Frame::payload`], so an undecodable command can still be answered.
    pub message: Result<MavMessage, DecodeError>,
    /// The whole frame as received, signature included.
    pub raw: Vec<u8>,
    /// Whether the MAVLink 2 signed flag is set (says nothing about validity).
    pub signed: bool,
    /// Whether the CRC was checked: false only for message ids the dialect does not know.
    pub crc_checked: bool,
}

impl Frame {
    fn header_len(&self) -> usize {
        match self.version {
            MavlinkVersion::V1 => V1_HEADER_LEN,
            MavlinkVersion::V2 => V2_HEADER_LEN,
        }
    }

    /// The payload bytes as received (MAVLink 2 payloads may be truncated of trailing zeros).
    pub fn payload(&self) -> &[u8] {
        let start = self.header_len();
        &self.raw[start..start + usize::from(self.raw[1])]
    }

    /// MAVLink 2 incompatibility flags (0 for MAVLink 1).
    pub fn incompat_flags(&self) -> u8 {
        match self.version {
            MavlinkVersion::V1 => 0,
            MavlinkVersion::V2 => self.raw[2],
        }
    }

    /// The signature trailer, if the frame is signed.
    pub fn signature(&self) -> Option<Signature> {
        if !self.signed {
            return None;
        }
        let t = &self.raw[self.raw.len() - SIGNATURE_LEN..];
        let mut ts = [0u8; 8];
        ts[..6].copy_from_slice(&t[1..7]);
        let mut value = [0u8; 6];
        value.copy_from_slice(&t[7..13]);
        Some(Signature {
            link_id: t[0],
            timestamp: u64::from_le_bytes(ts),
            value,
        })
    }
}

/// What a scan position holds.
// Not boxed: a candidate is built and taken apart at once, and a box was one allocation per
// frame on the receive path.
#[allow(clippy::large_enum_variant)]
enum Candidate {
    /// A frame of `len` bytes.
    Frame(Frame, usize),
    /// A CRC-valid frame we must refuse as a whole (`len` bytes).
    Refused(FrameError),
    /// Not a frame: skip one byte. The error describes a run starting here.
    Skip(FrameError),
}

/// Parse every frame in one datagram. Never panics, never keeps bytes for the next call.
pub fn parse_datagram(datagram: &[u8]) -> Vec<Result<Frame, FrameError>> {
    let mut out = Vec::new();
    let mut run: Option<FrameError> = None;
    let mut scan = Scan {
        buf: datagram,
        // Allocated on first use: only the look-ahead for unknown ids needs it.
        checked: Vec::new(),
    };
    let mut pos = 0;
    while pos < datagram.len() {
        match scan.candidate_at(pos, true) {
            Candidate::Frame(frame, len) => {
                flush_run(&mut out, &mut run, pos);
                out.push(Ok(frame));
                pos += len;
            }
            Candidate::Refused(err) => {
                flush_run(&mut out, &mut run, pos);
                pos += error_len(&err);
                out.push(Err(err));
            }
            Candidate::Skip(err) => {
                run.get_or_insert(err);
                pos += 1;
            }
        }
    }
    flush_run(&mut out, &mut run, datagram.len());
    out
}

fn error_len(err: &FrameError) -> usize {
    match err {
        FrameError::Garbage { len, .. }
        | FrameError::Truncated { len, .. }
        | FrameError::BadCrc { len, .. }
        | FrameError::UnsupportedFlags { len, .. } => *len,
    }
}

/// Close a run of skipped bytes that ends at `end`, fixing its length.
fn flush_run(out: &mut Vec<Result<Frame, FrameError>>, run: &mut Option<FrameError>, end: usize) {
    if let Some(mut err) = run.take() {
        match &mut err {
            FrameError::Garbage { offset, len }
            | FrameError::Truncated { offset, len, .. }
            | FrameError::BadCrc { offset, len, .. }
            | FrameError::UnsupportedFlags { offset, len, .. } => *len = end - *offset,
        }
        out.push(Err(err));
    }
}

/// Whether the dialect knows this message id (and so its CRC_EXTRA).
fn known_id(msg_id: u32) -> bool {
    MavMessage::default_message_from_id(msg_id).is_some()
}

/// One datagram being scanned, with a memo of "a CRC-checked frame starts here" so the
/// look-ahead for unknown ids stays linear in the datagram size even for hostile input.
struct Scan<'a> {
    buf: &'a [u8],
    checked: Vec<Option<bool>>,
}

impl Scan<'_> {
    fn checked_frame_at(&mut self, p: usize) -> bool {
        if !matches!(self.buf[p], STX_V1 | STX_V2) {
            return false;
        }
        if self.checked.is_empty() {
            self.checked = vec![None; self.buf.len()];
        }
        if let Some(known) = self.checked[p] {
            return known;
        }
        let found = matches!(self.candidate_at(p, false), Candidate::Frame(..));
        self.checked[p] = Some(found);
        found
    }

    /// Look at `buf[pos..]`. With `allow_unknown`, a frame of an unknown id may be returned (after
    /// the look-ahead described in the module doc); without it only CRC-checked frames count.
    fn candidate_at(&mut self, pos: usize, allow_unknown: bool) -> Candidate {
        let buf = self.buf;
        let rest = &buf[pos..];
        let garbage = || {
            Candidate::Skip(FrameError::Garbage {
                offset: pos,
                len: 1,
            })
        };
        let (version, header_len) = match rest[0] {
            STX_V1 => (MavlinkVersion::V1, V1_HEADER_LEN),
            STX_V2 => (MavlinkVersion::V2, V2_HEADER_LEN),
            _ => return garbage(),
        };
        let truncated = |needed: usize| {
            Candidate::Skip(FrameError::Truncated {
                offset: pos,
                len: 1,
                needed,
                available: rest.len(),
            })
        };
        if rest.len() < header_len + CRC_LEN {
            return truncated(header_len + CRC_LEN);
        }
        let payload_len = usize::from(rest[1]);
        let (flags, msg_id, header) = match version {
            MavlinkVersion::V1 => (
                0,
                u32::from(rest[5]),
                MavHeader {
                    sequence: rest[2],
                    system_id: u32::from(rest[3]),
                    component_id: rest[4],
                },
            ),
            MavlinkVersion::V2 => (
                rest[2],
                u32::from_le_bytes([rest[7], rest[8], rest[9], 0]),
                MavHeader {
                    sequence: rest[4],
                    system_id: u32::from(rest[5]),
                    component_id: rest[6],
                },
            ),
        };
        let signed = flags & IFLAG_SIGNED != 0;
        let total = header_len + payload_len + CRC_LEN + if signed { SIGNATURE_LEN } else { 0 };
        if rest.len() < total {
            return truncated(total);
        }
        let crc_end = header_len + payload_len;
        let crc_field = u16::from_le_bytes([rest[crc_end], rest[crc_end + 1]]);
        let known = known_id(msg_id);
        if known {
            let crc = calculate_crc(&rest[1..crc_end], MavMessage::extra_crc(msg_id));
            if crc != crc_field {
                return Candidate::Skip(FrameError::BadCrc {
                    offset: pos,
                    len: 1,
                    msg_id,
                });
            }
            if flags & !IFLAG_SIGNED != 0 {
                return Candidate::Refused(FrameError::UnsupportedFlags {
                    offset: pos,
                    len: total,
                    flags,
                });
            }
        } else {
            if !allow_unknown || flags & !IFLAG_SIGNED != 0 {
                return garbage();
            }
            // Junk containing an STX byte looks like an unknown message almost always (the dialect
            // uses a few hundred of 2^24 ids): believe it only if no checked frame starts inside.
            let checked_frame_inside = (pos + 1..pos + total).any(|p| self.checked_frame_at(p));
            if checked_frame_inside {
                return garbage();
            }
        }
        let payload = &rest[header_len..crc_end];
        let message = if known {
            match length_problem(version, msg_id, payload.len()) {
                Some(e) => Err(e),
                None => {
                    MavMessage::parse(version, msg_id, payload).map_err(|e| decode_error(msg_id, e))
                }
            }
        } else {
            Err(DecodeError::UnknownMessage { id: msg_id })
        };
        Candidate::Frame(
            Frame {
                version,
                header,
                msg_id,
                message,
                raw: rest[..total].to_vec(),
                signed,
                crc_checked: known,
            },
            total,
        )
    }
}

/// The largest payload of the messages the vehicle acts on (their `ENCODED_LEN`, extensions
/// included); `None` for the others, which are not checked here.
#[allow(deprecated)] // SET_MODE, MISSION_ITEM, MISSION_REQUEST: still sent by ground stations
fn max_payload(msg_id: u32) -> Option<usize> {
    use crate::dialect::*;
    use mavlink::MessageData;
    macro_rules! lens {
        ($($t:ty),* $(,)?) => {
            $(if msg_id == <$t>::ID { return Some(<$t>::ENCODED_LEN); })*
        };
    }
    lens!(
        HEARTBEAT_DATA,
        SET_MODE_DATA,
        PARAM_REQUEST_READ_DATA,
        PARAM_REQUEST_LIST_DATA,
        PARAM_SET_DATA,
        MISSION_ITEM_DATA,
        MISSION_REQUEST_DATA,
        MISSION_SET_CURRENT_DATA,
        MISSION_REQUEST_LIST_DATA,
        MISSION_COUNT_DATA,
        MISSION_CLEAR_ALL_DATA,
        MISSION_ACK_DATA,
        MISSION_REQUEST_INT_DATA,
        MISSION_ITEM_INT_DATA,
        COMMAND_INT_DATA,
        COMMAND_LONG_DATA,
        SET_ATTITUDE_TARGET_DATA,
        TIMESYNC_DATA,
        SETUP_SIGNING_DATA,
        RADIO_STATUS_DATA,
    );
    None
}

/// Why a known message's payload length is impossible, if it is (see
/// [`DecodeError::BadLength`]). MAVLink 1 frames must carry exactly the message's base
/// length (the length MAVLink 1 serialization gives, extensions excluded).
fn length_problem(version: MavlinkVersion, msg_id: u32, len: usize) -> Option<DecodeError> {
    let bad = |expected: String| DecodeError::BadLength {
        id: msg_id,
        len,
        expected,
    };
    match version {
        MavlinkVersion::V1 => {
            let base = MavMessage::default_message_from_id(msg_id)
                .map(|m| m.ser(MavlinkVersion::V1, &mut [0u8; 255]))?;
            (len != base).then(|| bad(format!("exactly {base} (MAVLink 1)")))
        }
        MavlinkVersion::V2 => {
            let max = max_payload(msg_id)?;
            (len > max).then(|| bad(format!("at most {max}")))
        }
    }
}

fn decode_error(id: u32, e: mavlink::error::ParserError) -> DecodeError {
    match e {
        mavlink::error::ParserError::InvalidEnum { enum_type, value } => DecodeError::InvalidEnum {
            id,
            enum_type,
            value,
        },
        mavlink::error::ParserError::UnknownMessage { id } => DecodeError::UnknownMessage { id },
        other => DecodeError::Invalid {
            id,
            reason: other.to_string(),
        },
    }
}

#[cfg(test)]
mod length_tests {
    use super::*;
    use crate::dialect::{COMMAND_LONG_DATA, MavCmd};
    use crate::encode::encode_v2_frame;

    fn arm() -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            target_system: 1,
            target_component: 1,
            param1: 1.0,
            ..Default::default()
        })
    }

    #[test]
    fn a_payload_longer_than_the_message_is_not_decoded() {
        let mut buf = [0u8; 255];
        let n = arm().ser(MavlinkVersion::V2, &mut buf);
        let extra = MavMessage::extra_crc(76);
        let ok = encode_v2_frame(255, 190, 0, 76, &buf[..n], extra, None);
        assert!(
            parse_datagram(&ok)[0]
                .as_ref()
                .is_ok_and(|f| f.message.is_ok())
        );
        let mut long = buf[..33].to_vec();
        long.extend_from_slice(&[7; 10]);
        let f = parse_datagram(&encode_v2_frame(255, 190, 0, 76, &long, extra, None));
        assert!(
            matches!(&f[0], Ok(f) if matches!(f.message, Err(DecodeError::BadLength { len: 43, .. }))),
            "{f:?}"
        );
    }

    #[test]
    fn a_short_mavlink1_payload_is_not_decoded() {
        let v1 = |payload: &[u8]| {
            let mut frame = vec![STX_V1, payload.len() as u8, 0, 255, 190, 76];
            frame.extend_from_slice(payload);
            let crc = calculate_crc(&frame[1..], MavMessage::extra_crc(76));
            frame.extend_from_slice(&crc.to_le_bytes());
            frame
        };
        let mut buf = [0u8; 255];
        let n = arm().ser(MavlinkVersion::V1, &mut buf);
        assert_eq!(n, 33);
        assert!(
            parse_datagram(&v1(&buf[..n]))[0]
                .as_ref()
                .is_ok_and(|f| f.message.is_ok())
        );
        let f = parse_datagram(&v1(&buf[..31]));
        assert!(
            matches!(&f[0], Ok(f) if matches!(f.message, Err(DecodeError::BadLength { len: 31, .. }))),
            "{f:?}"
        );
    }
}
