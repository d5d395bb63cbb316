//! MAVLink FTP (FILE_TRANSFER_PROTOCOL, message 110) payload codec, sans IO.
//!
//! The 251-byte `payload` of FILE_TRANSFER_PROTOCOL carries a 12-byte header and up to
//! [`MAX_DATA`] bytes of data (<https://mavlink.io/en/services/ftp.html>):
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | seq | u16 LE |
//! | 2 | session | u8 |
//! | 3 | opcode | u8 ([`Opcode`]) |
//! | 4 | size | u8 (bytes of data, or bytes asked for by a read) |
//! | 5 | req_opcode | u8 (in a reply: the opcode answered) |
//! | 6 | burst_complete | u8 (0/1) |
//! | 7 | padding | u8 |
//! | 8 | offset | u32 LE |
//! | 12 | data | `size` bytes |
//!
//! A NAK carries its [`NakError`] as the first data byte. The CRC the protocol uses
//! ([`crc32`], CalcFileCRC32 and the component-metadata file CRCs) is the reflected CRC-32
//! table run from a zero seed without final inversion, as ArduPilot, PX4 and QGroundControl
//! compute it (not `zlib.crc32`).

/// Bytes of the FILE_TRANSFER_PROTOCOL `payload` field.
pub const PAYLOAD_LEN: usize = 251;
/// Bytes of the FTP header inside the payload.
pub const HEADER_LEN: usize = 12;
/// Most data bytes one message carries.
pub const MAX_DATA: usize = PAYLOAD_LEN - HEADER_LEN;

/// FTP opcodes. Values a request may carry that the spec does not define are kept as
/// [`Opcode::Unknown`] so that they can be refused with [`NakError::UnknownCommand`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Opcode {
    /// 0: ignored, always ACKed.
    None,
    /// 1: close the session's file.
    TerminateSession,
    /// 2: close every session.
    ResetSessions,
    /// 3: list a directory from entry `offset`.
    ListDirectory,
    /// 4: open a file for reading; the ACK carries its size.
    OpenFileRO,
    /// 5: read `size` bytes at `offset`.
    ReadFile,
    /// 6: create a file for writing.
    CreateFile,
    /// 7: write data at `offset`.
    WriteFile,
    /// 8: remove a file.
    RemoveFile,
    /// 9: create a directory.
    CreateDirectory,
    /// 10: remove a directory.
    RemoveDirectory,
    /// 11: open a file for writing.
    OpenFileWO,
    /// 12: truncate a file to `offset`.
    TruncateFile,
    /// 13: rename (data: two NUL-separated paths).
    Rename,
    /// 14: CRC-32 of a file.
    CalcFileCRC32,
    /// 15: stream the file from `offset` in several ACKs, the last with `burst_complete`.
    BurstReadFile,
    /// 16: MAVProxy/ArduPilot extension, ListDirectory with modification times.
    ListDirectoryWithTime,
    /// 128: positive reply.
    Ack,
    /// 129: negative reply, the error in data\[0\].
    Nak,
    /// Any other value.
    Unknown(u8),
}

impl Opcode {
    /// The opcode a byte stands for.
    pub fn from_u8(v: u8) -> Self {
        use Opcode::*;
        match v {
            0 => None,
            1 => TerminateSession,
            2 => ResetSessions,
            3 => ListDirectory,
            4 => OpenFileRO,
            5 => ReadFile,
            6 => CreateFile,
            7 => WriteFile,
            8 => RemoveFile,
            9 => CreateDirectory,
            10 => RemoveDirectory,
            11 => OpenFileWO,
            12 => TruncateFile,
            13 => Rename,
            14 => CalcFileCRC32,
            15 => BurstReadFile,
            16 => ListDirectoryWithTime,
            128 => Ack,
            129 => Nak,
            other => Unknown(other),
        }
    }

    /// The byte on the wire.
    pub fn to_u8(self) -> u8 {
        use Opcode::*;
        match self {
            None => 0,
            TerminateSession => 1,
            ResetSessions => 2,
            ListDirectory => 3,
            OpenFileRO => 4,
            ReadFile => 5,
            CreateFile => 6,
            WriteFile => 7,
            RemoveFile => 8,
            CreateDirectory => 9,
            RemoveDirectory => 10,
            OpenFileWO => 11,
            TruncateFile => 12,
            Rename => 13,
            CalcFileCRC32 => 14,
            BurstReadFile => 15,
            ListDirectoryWithTime => 16,
            Ack => 128,
            Nak => 129,
            Unknown(v) => v,
        }
    }

    /// Whether the opcode would change the file system (a read-only server refuses these).
    pub fn writes(self) -> bool {
        use Opcode::*;
        matches!(
            self,
            CreateFile
                | WriteFile
                | RemoveFile
                | CreateDirectory
                | RemoveDirectory
                | OpenFileWO
                | TruncateFile
                | Rename
        )
    }
}

/// NAK error codes (data\[0\] of a NAK).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum NakError {
    /// 0: no error.
    None = 0,
    /// 1: unknown failure.
    Fail = 1,
    /// 2: failure with an errno in data\[1\].
    FailErrno = 2,
    /// 3: `size` is invalid for the command.
    InvalidDataSize = 3,
    /// 4: the session is not open.
    InvalidSession = 4,
    /// 5: every session is in use.
    NoSessionsAvailable = 5,
    /// 6: offset at or past the end of the file or listing.
    EndOfFile = 6,
    /// 7: the opcode is not supported.
    UnknownCommand = 7,
    /// 8: the file or directory exists.
    FileExists = 8,
    /// 9: the file or directory is write-protected.
    FileProtected = 9,
    /// 10: no such file or directory.
    FileNotFound = 10,
}

impl NakError {
    /// The error a byte stands for, if the spec defines it.
    pub fn from_u8(v: u8) -> Option<Self> {
        use NakError::*;
        Some(match v {
            0 => None,
            1 => Fail,
            2 => FailErrno,
            3 => InvalidDataSize,
            4 => InvalidSession,
            5 => NoSessionsAvailable,
            6 => EndOfFile,
            7 => UnknownCommand,
            8 => FileExists,
            9 => FileProtected,
            10 => FileNotFound,
            _ => return Option::None,
        })
    }
}

/// One FTP message: the header fields and the data.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FtpMessage {
    /// Sequence number; a reply carries the request's plus one.
    pub seq: u16,
    /// Session id.
    pub session: u8,
    /// What this message is.
    pub opcode: Opcode,
    /// Data length, or for ReadFile/BurstReadFile requests the bytes asked for.
    pub size: u8,
    /// In a reply, the opcode of the request answered.
    pub req_opcode: Opcode,
    /// Last ACK of a burst.
    pub burst_complete: bool,
    /// File offset (or directory entry index).
    pub offset: u32,
    /// Data bytes (at most [`MAX_DATA`]).
    pub data: Vec<u8>,
}

/// A payload whose `size` field is larger than the data area: the header is still readable
/// (so a server can NAK it with [`NakError::InvalidDataSize`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("FTP size {} exceeds the {MAX_DATA} data bytes", .0.size)]
pub struct BadSize(pub FtpMessage);

impl FtpMessage {
    /// A request (no data beyond what `data` holds; `size` = data length).
    pub fn request(seq: u16, session: u8, opcode: Opcode, offset: u32, data: Vec<u8>) -> Self {
        let mut data = data;
        data.truncate(MAX_DATA);
        Self {
            seq,
            session,
            opcode,
            size: data.len() as u8,
            req_opcode: Opcode::None,
            burst_complete: false,
            offset,
            data,
        }
    }

    /// Decode a FILE_TRANSFER_PROTOCOL payload. Data beyond `size` is padding and dropped.
    pub fn decode(payload: &[u8; PAYLOAD_LEN]) -> Result<Self, BadSize> {
        let size = payload[4];
        let mut m = Self {
            seq: u16::from_le_bytes([payload[0], payload[1]]),
            session: payload[2],
            opcode: Opcode::from_u8(payload[3]),
            size,
            req_opcode: Opcode::from_u8(payload[5]),
            burst_complete: payload[6] != 0,
            offset: u32::from_le_bytes([payload[8], payload[9], payload[10], payload[11]]),
            data: Vec::new(),
        };
        if usize::from(size) > MAX_DATA {
            return Err(BadSize(m));
        }
        m.data = payload[HEADER_LEN..HEADER_LEN + usize::from(size)].to_vec();
        Ok(m)
    }

    /// Encode into a FILE_TRANSFER_PROTOCOL payload (zero padded; data past [`MAX_DATA`]
    /// is cut, which the constructors never produce).
    pub fn encode(&self) -> [u8; PAYLOAD_LEN] {
        let mut p = [0u8; PAYLOAD_LEN];
        p[0..2].copy_from_slice(&self.seq.to_le_bytes());
        p[2] = self.session;
        p[3] = self.opcode.to_u8();
        p[4] = self.size;
        p[5] = self.req_opcode.to_u8();
        p[6] = u8::from(self.burst_complete);
        p[8..12].copy_from_slice(&self.offset.to_le_bytes());
        let n = self.data.len().min(MAX_DATA);
        p[HEADER_LEN..HEADER_LEN + n].copy_from_slice(&self.data[..n]);
        p
    }

    /// The ACK of this request carrying `data` (session and offset echoed).
    pub fn ack(&self, data: Vec<u8>) -> Self {
        let mut data = data;
        data.truncate(MAX_DATA);
        Self {
            seq: self.seq.wrapping_add(1),
            session: self.session,
            opcode: Opcode::Ack,
            size: data.len() as u8,
            req_opcode: self.opcode,
            burst_complete: false,
            offset: self.offset,
            data,
        }
    }

    /// The NAK of this request with `error`.
    pub fn nak(&self, error: NakError) -> Self {
        let mut m = self.ack(vec![error as u8]);
        m.opcode = Opcode::Nak;
        m
    }

    /// The error of a NAK (`None` for other messages or an undefined code).
    pub fn nak_error(&self) -> Option<NakError> {
        (self.opcode == Opcode::Nak)
            .then(|| self.data.first().copied().and_then(NakError::from_u8))
            .flatten()
    }

    /// The data as a path: up to the first NUL, ASCII/UTF-8 (`None` if not UTF-8).
    pub fn path(&self) -> Option<&str> {
        let end = self
            .data
            .iter()
            .position(|b| *b == 0)
            .unwrap_or(self.data.len());
        std::str::from_utf8(&self.data[..end]).ok()
    }
}

const fn crc_table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}

static CRC_TABLE: [u32; 256] = crc_table();

/// CRC-32 as MAVLink FTP and component metadata use it: reflected polynomial 0xEDB88320,
/// seed `state` (0 for a whole file), no final inversion.
pub fn crc32(state: u32, data: &[u8]) -> u32 {
    data.iter().fold(state, |s, b| {
        CRC_TABLE[((s ^ u32::from(*b)) & 0xff) as usize] ^ (s >> 8)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn header_layout_matches_the_spec() {
        let m = FtpMessage {
            seq: 0x0102,
            session: 3,
            opcode: Opcode::BurstReadFile,
            size: 2,
            req_opcode: Opcode::OpenFileRO,
            burst_complete: true,
            offset: 0x0A0B0C0D,
            data: vec![0xAA, 0xBB],
        };
        let p = m.encode();
        assert_eq!(
            &p[..14],
            &[
                0x02, 0x01, 3, 15, 2, 4, 1, 0, 0x0D, 0x0C, 0x0B, 0x0A, 0xAA, 0xBB
            ]
        );
        assert!(p[14..].iter().all(|b| *b == 0));
        assert_eq!(FtpMessage::decode(&p), Ok(m));
    }

    #[test]
    fn every_defined_opcode_round_trips_and_unknown_ones_are_kept() {
        for v in 0..=255u8 {
            assert_eq!(Opcode::from_u8(v).to_u8(), v);
        }
        assert_eq!(Opcode::from_u8(17), Opcode::Unknown(17));
        assert_eq!(Opcode::from_u8(129), Opcode::Nak);
        for v in 0..=10u8 {
            assert_eq!(NakError::from_u8(v).map(|e| e as u8), Some(v));
        }
        assert_eq!(NakError::from_u8(11), None);
    }

    #[test]
    fn oversized_size_field_keeps_the_header_for_the_nak() {
        let mut p = FtpMessage::request(7, 1, Opcode::ReadFile, 0, vec![]).encode();
        p[4] = 240;
        let Err(BadSize(h)) = FtpMessage::decode(&p) else {
            panic!("size 240 accepted")
        };
        assert_eq!((h.seq, h.opcode), (7, Opcode::ReadFile));
        let nak = h.nak(NakError::InvalidDataSize);
        assert_eq!((nak.seq, nak.size), (8, 1));
        assert_eq!(nak.nak_error(), Some(NakError::InvalidDataSize));
        assert_eq!(nak.req_opcode, Opcode::ReadFile);
    }

    #[test]
    fn replies_echo_session_offset_and_bump_seq() {
        let r = FtpMessage::request(u16::MAX, 9, Opcode::OpenFileRO, 5, b"a/b\0junk".to_vec());
        assert_eq!(r.path(), Some("a/b"));
        let a = r.ack(vec![1, 2, 3, 4]);
        assert_eq!((a.seq, a.session, a.offset, a.size), (0, 9, 5, 4));
        assert_eq!(a.opcode, Opcode::Ack);
        assert_eq!(a.nak_error(), None);
    }

    #[test]
    fn crc32_is_the_zero_seeded_uninverted_variant() {
        // zlib.crc32(b"123456789") is 0xCBF43926; seeding with 0 and not inverting gives
        // this value (as MAVProxy's `local_file_crc` and ArduPilot's crc_crc32 compute).
        assert_eq!(crc32(0, b"123456789"), 0x2DFD_2D88);
        assert_eq!(crc32(crc32(0, b"1234"), b"56789"), crc32(0, b"123456789"));
        assert_eq!(crc32(0, b""), 0);
    }

    proptest! {
        #[test]
        fn any_message_round_trips(seq: u16, session: u8, op: u8, req: u8, burst: bool,
                                   offset: u32, data in proptest::collection::vec(any::<u8>(), 0..=MAX_DATA)) {
            let m = FtpMessage {
                seq, session, opcode: Opcode::from_u8(op), size: data.len() as u8,
                req_opcode: Opcode::from_u8(req), burst_complete: burst, offset, data,
            };
            prop_assert_eq!(FtpMessage::decode(&m.encode()), Ok(m));
        }

        #[test]
        fn any_payload_decodes_without_panic(bytes in proptest::collection::vec(any::<u8>(), PAYLOAD_LEN)) {
            let mut p = [0u8; PAYLOAD_LEN];
            p.copy_from_slice(&bytes);
            match FtpMessage::decode(&p) {
                Ok(m) => prop_assert!(m.data.len() == usize::from(p[4])),
                Err(BadSize(h)) => prop_assert!(usize::from(h.size) > MAX_DATA),
            }
        }
    }
}
