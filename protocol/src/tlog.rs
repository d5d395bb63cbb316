//! `.tlog` records: the log format of MAVProxy, QGroundControl and pymavlink's `mavlogdump.py`.
//!
//! A record is an 8-byte big-endian timestamp (µs since the Unix epoch, by convention) followed
//! by one raw frame. Frames are stored without their signature so a log never carries anything
//! derived from the key: the 13-byte trailer is cut and the signed flag cleared. The CRC does
//! not cover the trailer but does cover the flags byte, so the CRC is then corrected. MAVLink's
//! CRC-16 is affine in its input, so the correction needs only the changed bit, not the
//! message's CRC_EXTRA: crc(x ⊕ d) = crc(x) ⊕ crc(d) ⊕ crc(0…0) for inputs of equal length.
//! That keeps the log valid even for message ids our dialect does not know.
//!
//! SETUP_SIGNING carries the secret key in its payload, so it must never be logged at all:
//! callers check [`never_log`] before writing a record.

use mavlink::MessageData;

use crate::dialect::SETUP_SIGNING_DATA;

use mavlink::calculate_crc;

use crate::frame::{CRC_LEN, IFLAG_SIGNED, SIGNATURE_LEN, STX_V2, V2_HEADER_LEN};

/// SETUP_SIGNING message id.
pub const SETUP_SIGNING_ID: u32 = SETUP_SIGNING_DATA::ID;

/// Whether frames of this message id must stay out of logs (they carry key material).
pub fn never_log(msg_id: u32) -> bool {
    msg_id == SETUP_SIGNING_ID
}

/// A signed MAVLink 2 frame with its signature removed and the CRC fixed; any other input
/// (unsigned, MAVLink 1, or not a consistent frame) is returned unchanged.
pub fn strip_signature(frame: &[u8]) -> Vec<u8> {
    let is_signed_v2 = frame.len() > V2_HEADER_LEN
        && frame[0] == STX_V2
        && frame[2] & IFLAG_SIGNED != 0
        && frame.len() == V2_HEADER_LEN + usize::from(frame[1]) + CRC_LEN + SIGNATURE_LEN;
    if !is_signed_v2 {
        return frame.to_vec();
    }
    let mut out = frame[..frame.len() - SIGNATURE_LEN].to_vec();
    out[2] &= !IFLAG_SIGNED;
    // The CRC input is bytes 1..crc_end followed by CRC_EXTRA; the change is one bit in the
    // flags byte (index 1 of that input). Any CRC_EXTRA works: it is equal on both sides.
    let crc_end = out.len() - CRC_LEN;
    let n = crc_end - 1;
    let mut delta = vec![0u8; n];
    delta[1] = IFLAG_SIGNED;
    let zeros = vec![0u8; n];
    let fix = calculate_crc(&delta, 0) ^ calculate_crc(&zeros, 0);
    let old = u16::from_le_bytes([out[crc_end], out[crc_end + 1]]);
    out[crc_end..].copy_from_slice(&(old ^ fix).to_le_bytes());
    out
}

/// One `.tlog` record: `timestamp_us` big-endian, then the frame without its signature.
pub fn tlog_record(timestamp_us: u64, frame_bytes: &[u8]) -> Vec<u8> {
    let mut record = timestamp_us.to_be_bytes().to_vec();
    record.extend_from_slice(&strip_signature(frame_bytes));
    record
}
