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

use crate::frame::{CRC_LEN, IFLAG_SIGNED, SIGNATURE_LEN, STX_V2, V2_HEADER_LEN};

/// SETUP_SIGNING message id.
pub const SETUP_SIGNING_ID: u32 = SETUP_SIGNING_DATA::ID;

/// Whether frames of this message id must stay out of logs (they carry key material).
pub fn never_log(msg_id: u32) -> bool {
    msg_id == SETUP_SIGNING_ID
}

/// The CRC correction for clearing the signed flag of a frame whose CRC input (bytes
/// 1..crc_end, then CRC_EXTRA) is `n + 1` bytes long, for every `n` a frame can have (9 header
/// bytes after the magic + at most 255 payload bytes): crc(Δ) ⊕ crc(0…0), which with the
/// X.25 accumulation is the accumulation from 0 over Δ minus its leading zero byte.
const CRC_FIX: [u16; 265] = crc_fixes();

const fn crc_fixes() -> [u16; 265] {
    let mut table = [0u16; 265];
    let mut n = 2;
    while n < table.len() {
        // Δ = [0, IFLAG_SIGNED, 0, …] of n bytes, then CRC_EXTRA's place (0 in the difference).
        let mut crc: u16 = 0;
        let mut i = 1;
        while i <= n {
            let byte = if i == 1 { IFLAG_SIGNED } else { 0 };
            let mut tmp = byte ^ (crc & 0xff) as u8;
            tmp ^= tmp << 4;
            let t = tmp as u16;
            crc = (crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4);
            i += 1;
        }
        table[n] = crc;
        n += 1;
    }
    table
}

/// Whether `frame` is a whole signed MAVLink 2 frame.
fn is_signed_v2(frame: &[u8]) -> bool {
    frame.len() > V2_HEADER_LEN
        && frame[0] == STX_V2
        && frame[2] & IFLAG_SIGNED != 0
        && frame.len() == V2_HEADER_LEN + usize::from(frame[1]) + CRC_LEN + SIGNATURE_LEN
}

/// Append `frame` to `out` without its signature, with the CRC fixed (see the module doc);
/// any other input (unsigned, MAVLink 1, or not a consistent frame) is appended unchanged.
pub fn append_stripped(out: &mut Vec<u8>, frame: &[u8]) {
    if !is_signed_v2(frame) {
        out.extend_from_slice(frame);
        return;
    }
    let start = out.len();
    out.extend_from_slice(&frame[..frame.len() - SIGNATURE_LEN]);
    let f = &mut out[start..];
    f[2] &= !IFLAG_SIGNED;
    // The CRC input is bytes 1..crc_end followed by CRC_EXTRA; the change is one bit in the
    // flags byte (index 1 of that input). Any CRC_EXTRA works: it is equal on both sides.
    let crc_end = f.len() - CRC_LEN;
    let fix = CRC_FIX[crc_end - 1];
    let old = u16::from_le_bytes([f[crc_end], f[crc_end + 1]]);
    f[crc_end..].copy_from_slice(&(old ^ fix).to_le_bytes());
}

/// A signed MAVLink 2 frame with its signature removed and the CRC fixed; any other input
/// (unsigned, MAVLink 1, or not a consistent frame) is returned unchanged.
pub fn strip_signature(frame: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(frame.len());
    append_stripped(&mut out, frame);
    out
}

/// Append one `.tlog` record to `out`: `timestamp_us` big-endian, then the frame without its
/// signature. Nothing is allocated once `out` has grown to its working size.
pub fn append_tlog_record(out: &mut Vec<u8>, timestamp_us: u64, frame_bytes: &[u8]) {
    out.extend_from_slice(&timestamp_us.to_be_bytes());
    append_stripped(out, frame_bytes);
}

/// One `.tlog` record: `timestamp_us` big-endian, then the frame without its signature.
pub fn tlog_record(timestamp_us: u64, frame_bytes: &[u8]) -> Vec<u8> {
    let mut record = Vec::with_capacity(8 + frame_bytes.len());
    append_tlog_record(&mut record, timestamp_us, frame_bytes);
    record
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::calculate_crc;

    #[test]
    fn the_crc_fix_table_is_the_difference_of_the_two_crcs() {
        // The definition the table replaces: crc(Δ) ⊕ crc(0…0) with any CRC_EXTRA.
        for (n, &table) in CRC_FIX.iter().enumerate().skip(2) {
            let mut delta = vec![0u8; n];
            delta[1] = IFLAG_SIGNED;
            let zeros = vec![0u8; n];
            for extra in [0, 0x5a, 0xff] {
                let fix = calculate_crc(&delta, extra) ^ calculate_crc(&zeros, extra);
                assert_eq!(table, fix, "n = {n}, extra = {extra}");
            }
        }
    }
}
