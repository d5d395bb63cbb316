//! A read-only MAVLink FTP server as a pure state machine: one request and the vehicle
//! clock in, the replies out (a burst read gives several).
//!
//! What it serves (see docs/protocol.md, "MAVLink FTP and component metadata"):
//! - `@PARAM/param.pck` (`?withdefaults=1` adds defaults): the parameter values in
//!   ArduPilot's packed format, taken when the file is opened ([`crate::params::pck`]);
//! - `metadata/general.json` and `metadata/parameters.json`: the component metadata
//!   generated at boot from the parameter table ([`crate::params::meta`]).
//!
//! Limits: at most [`MAX_SESSIONS`] open files; a session idle for [`STALE_AFTER`] s of
//! vehicle time is closed when room is needed or it is next used; a burst is at most
//! [`BURST_PACKETS`] messages. Sessions belong to the (peer, system, component) that opened
//! them, with the session id the client asked for (as ArduPilot does, which MAVProxy relies
//! on; QGroundControl takes the id from the ACK, which is the same). Nothing is writable:
//! every writing opcode is NAKed FileProtected; anything the spec does not define,
//! UnknownCommand.

// COMPONENT_INFORMATION is deprecated in favour of COMPONENT_METADATA, but older ground
// stations still ask for it; answering it is the point.
#![allow(deprecated)]

use super::mission::Sender;
use crate::params::{ParamStore, meta, pck};
use heli_protocol::MavMessage;
use heli_protocol::dialect::{
    COMPONENT_INFORMATION_DATA, COMPONENT_METADATA_DATA, FILE_TRANSFER_PROTOCOL_DATA,
};
use heli_protocol::ftp::{BadSize, FtpMessage, MAX_DATA, NakError, Opcode, crc32};
use heli_protocol::mavlink::MessageData;
use std::sync::Arc;

/// COMPONENT_METADATA's message id (answered to REQUEST_MESSAGE).
pub const COMPONENT_METADATA: u32 = COMPONENT_METADATA_DATA::ID;
/// COMPONENT_INFORMATION's message id (answered to REQUEST_MESSAGE).
pub const COMPONENT_INFORMATION: u32 = COMPONENT_INFORMATION_DATA::ID;
/// Open files at once (over all clients).
pub const MAX_SESSIONS: usize = 4;
/// Seconds (vehicle clock) after which an unused session is stale.
pub const STALE_AFTER: f64 = 10.0;
/// Most messages one BurstReadFile request is answered with.
pub const BURST_PACKETS: usize = 32;

/// Who opened a session: link peer, system id, component id.
pub type Owner = (crate::link::PeerId, u8, u8);

#[derive(Debug)]
struct Session {
    owner: Owner,
    id: u8,
    file: Arc<[u8]>,
    used: f64,
}

/// The server: the boot-time files and the open sessions.
#[derive(Debug)]
pub struct FtpServer {
    general: Arc<[u8]>,
    parameters: Arc<[u8]>,
    sessions: Vec<Session>,
}

/// What a path names.
enum Node {
    Dir(Vec<String>),
    File(Arc<[u8]>),
}

impl FtpServer {
    /// A server whose metadata describes `store` (the parameters at boot).
    pub fn new(store: &ParamStore) -> Self {
        let (general, parameters) = meta::files(store);
        Self {
            general: general.into(),
            parameters: parameters.into(),
            sessions: Vec::new(),
        }
    }

    /// CRC-32 and `mftp://` URI of general.json, for COMPONENT_METADATA/INFORMATION.
    pub fn general_metadata(&self) -> (u32, String) {
        (crc32(0, &self.general), meta::uri(meta::GENERAL_PATH))
    }

    /// Number of open sessions.
    pub fn open_sessions(&self) -> usize {
        self.sessions.len()
    }

    fn lookup(&self, raw: &str, params: &ParamStore) -> Option<Node> {
        let (path, query) = raw.split_once('?').unwrap_or((raw, ""));
        let path = path.trim_matches('/');
        match path {
            "" | "." => Some(Node::Dir(vec!["D@PARAM".into(), "Dmetadata".into()])),
            "metadata" => Some(Node::Dir(vec![
                format!("Fgeneral.json\t{}", self.general.len()),
                format!("Fparameters.json\t{}", self.parameters.len()),
            ])),
            "@PARAM" => {
                let size = pck::param_pck(params, false).len();
                Some(Node::Dir(vec![format!("Fparam.pck\t{size}")]))
            }
            meta::GENERAL_PATH => Some(Node::File(self.general.clone())),
            meta::PARAMETERS_PATH => Some(Node::File(self.parameters.clone())),
            "@PARAM/param.pck" => {
                let defaults = query.split('&').any(|q| q == "withdefaults=1");
                Some(Node::File(pck::param_pck(params, defaults).into()))
            }
            _ => None,
        }
    }

    /// Answer one request from `owner` at vehicle time `now`.
    pub fn handle(
        &mut self,
        owner: Owner,
        req: &FtpMessage,
        now: f64,
        params: &ParamStore,
    ) -> Vec<FtpMessage> {
        self.sessions.retain(|s| now - s.used <= STALE_AFTER);
        let nak = |e| vec![req.nak(e)];
        match req.opcode {
            Opcode::None => vec![req.ack(Vec::new())],
            Opcode::TerminateSession => match self.position(owner, req.session) {
                Some(i) => {
                    self.sessions.remove(i);
                    vec![req.ack(Vec::new())]
                }
                None => nak(NakError::InvalidSession),
            },
            Opcode::ResetSessions => {
                // Only the asker's own sessions: one ground station must not be able to
                // cut another's download short.
                self.sessions.retain(|s| s.owner != owner);
                vec![req.ack(Vec::new())]
            }
            Opcode::ListDirectory => self.list(req, params),
            Opcode::OpenFileRO => self.open(owner, req, now, params),
            Opcode::ReadFile | Opcode::BurstReadFile => self.read(owner, req, now),
            Opcode::CalcFileCRC32 => match req.path().and_then(|p| self.lookup(p, params)) {
                Some(Node::File(f)) => vec![req.ack(crc32(0, &f).to_le_bytes().to_vec())],
                Some(Node::Dir(_)) => nak(NakError::Fail),
                None => nak(NakError::FileNotFound),
            },
            op if op.writes() => nak(NakError::FileProtected),
            _ => nak(NakError::UnknownCommand),
        }
    }

    fn position(&self, owner: Owner, id: u8) -> Option<usize> {
        self.sessions
            .iter()
            .position(|s| s.owner == owner && s.id == id)
    }

    fn list(&self, req: &FtpMessage, params: &ParamStore) -> Vec<FtpMessage> {
        let Some(Node::Dir(entries)) = req.path().and_then(|p| self.lookup(p, params)) else {
            return vec![req.nak(NakError::FileNotFound)];
        };
        let start = req.offset as usize;
        if start >= entries.len() {
            return vec![req.nak(NakError::EndOfFile)];
        }
        let mut data = Vec::new();
        for e in &entries[start..] {
            if data.len() + e.len() + 1 > MAX_DATA {
                break;
            }
            data.extend_from_slice(e.as_bytes());
            data.push(0);
        }
        vec![req.ack(data)]
    }

    fn open(
        &mut self,
        owner: Owner,
        req: &FtpMessage,
        now: f64,
        params: &ParamStore,
    ) -> Vec<FtpMessage> {
        let file = match req.path().and_then(|p| self.lookup(p, params)) {
            Some(Node::File(f)) => f,
            Some(Node::Dir(_)) => return vec![req.nak(NakError::Fail)],
            None => return vec![req.nak(NakError::FileNotFound)],
        };
        // Re-opening one's own session (a retried open, or a new file in the same session)
        // replaces it, as ArduPilot does.
        if let Some(i) = self.position(owner, req.session) {
            self.sessions.remove(i);
        }
        if self.sessions.len() >= MAX_SESSIONS {
            return vec![req.nak(NakError::NoSessionsAvailable)];
        }
        let size = file.len() as u32;
        self.sessions.push(Session {
            owner,
            id: req.session,
            file,
            used: now,
        });
        let mut ack = req.ack(size.to_le_bytes().to_vec());
        ack.offset = 0;
        vec![ack]
    }

    fn read(&mut self, owner: Owner, req: &FtpMessage, now: f64) -> Vec<FtpMessage> {
        let Some(i) = self.position(owner, req.session) else {
            return vec![req.nak(NakError::InvalidSession)];
        };
        let s = &mut self.sessions[i];
        s.used = now;
        let file = s.file.clone();
        let start = req.offset as usize;
        if start >= file.len() {
            return vec![req.nak(NakError::EndOfFile)];
        }
        // `size` is how much the client wants per message; 0 (or more than fits) means "as
        // much as fits".
        let chunk = match usize::from(req.size) {
            0 => MAX_DATA,
            n => n.min(MAX_DATA),
        };
        let packets = if req.opcode == Opcode::BurstReadFile {
            BURST_PACKETS
        } else {
            1
        };
        let mut out = Vec::new();
        let mut at = start;
        while out.len() < packets && at < file.len() {
            let end = (at + chunk).min(file.len());
            let mut m = req.ack(file[at..end].to_vec());
            m.offset = at as u32;
            at = end;
            out.push(m);
        }
        if req.opcode == Opcode::BurstReadFile
            && let Some(last) = out.last_mut()
        {
            last.burst_complete = true;
        }
        out
    }
}

impl super::VehicleLink {
    /// A FILE_TRANSFER_PROTOCOL request addressed to us: the replies go to its sender only.
    pub(super) fn ftp_request(&mut self, from: Sender, m: &FILE_TRANSFER_PROTOCOL_DATA) {
        let req = match FtpMessage::decode(&m.payload) {
            Ok(r) => r,
            Err(BadSize(h)) => {
                let nak = h.nak(NakError::InvalidDataSize);
                self.ftp_reply(&from, &nak);
                return;
            }
        };
        let owner = (from.peer, from.system, from.component);
        for r in self.ftp.handle(owner, &req, self.now, &self.params) {
            self.ftp_reply(&from, &r);
        }
    }

    fn ftp_reply(&mut self, to: &Sender, r: &FtpMessage) {
        let msg = MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: to.system,
            target_component: to.component,
            payload: r.encode(),
        });
        self.send_to(to.peer, msg);
    }

    /// COMPONENT_METADATA (397): where general.json is, and its CRC.
    pub(super) fn component_metadata(&self) -> MavMessage {
        let (crc, uri) = self.ftp.general_metadata();
        MavMessage::COMPONENT_METADATA(COMPONENT_METADATA_DATA {
            time_boot_ms: (self.now * 1000.0) as u32,
            file_crc: crc,
            uri: uri.as_str().into(),
        })
    }

    /// COMPONENT_INFORMATION (395, deprecated, still asked for by older ground stations).
    pub(super) fn component_information(&self) -> MavMessage {
        let (crc, uri) = self.ftp.general_metadata();
        MavMessage::COMPONENT_INFORMATION(COMPONENT_INFORMATION_DATA {
            time_boot_ms: (self.now * 1000.0) as u32,
            general_metadata_file_crc: crc,
            general_metadata_uri: uri.as_str().into(),
            peripherals_metadata_file_crc: 0,
            peripherals_metadata_uri: "".into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::PeerId;

    const A: Owner = (1 as PeerId, 255, 190);
    const B: Owner = (2 as PeerId, 255, 191);

    fn server() -> (FtpServer, ParamStore) {
        let store = ParamStore::default();
        (FtpServer::new(&store), store)
    }

    fn req(op: Opcode, session: u8, offset: u32, data: &[u8]) -> FtpMessage {
        FtpMessage::request(10, session, op, offset, data.to_vec())
    }

    fn read_req(op: Opcode, session: u8, offset: u32, size: u8) -> FtpMessage {
        let mut r = req(op, session, offset, &[]);
        r.size = size;
        r
    }

    /// Open `path` in `session` as `who`; returns the announced size.
    fn open(s: &mut FtpServer, p: &ParamStore, who: Owner, session: u8, path: &str) -> u32 {
        let r = s.handle(
            who,
            &req(Opcode::OpenFileRO, session, 0, path.as_bytes()),
            0.0,
            p,
        );
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].opcode, Opcode::Ack, "open {path}: {:?}", r[0]);
        assert_eq!((r[0].seq, r[0].session, r[0].size), (11, session, 4));
        u32::from_le_bytes([r[0].data[0], r[0].data[1], r[0].data[2], r[0].data[3]])
    }

    fn nak_of(r: &[FtpMessage]) -> Option<NakError> {
        assert_eq!(r.len(), 1);
        r[0].nak_error()
    }

    #[test]
    fn root_and_metadata_directories_list_with_sizes_then_eof() {
        let (mut s, p) = server();
        let r = s.handle(A, &req(Opcode::ListDirectory, 0, 0, b"/"), 0.0, &p);
        assert_eq!(r[0].data, b"D@PARAM\0Dmetadata\0");
        let r = s.handle(A, &req(Opcode::ListDirectory, 0, 0, b"metadata"), 0.0, &p);
        let text = String::from_utf8(r[0].data.clone()).expect("ascii");
        assert!(text.starts_with("Fgeneral.json\t") && text.contains("\0Fparameters.json\t"));
        let r = s.handle(A, &req(Opcode::ListDirectory, 0, 2, b"metadata"), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::EndOfFile));
        let r = s.handle(A, &req(Opcode::ListDirectory, 0, 0, b"/nope"), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::FileNotFound));
    }

    #[test]
    fn read_file_returns_the_file_and_eof_past_its_end() {
        let (mut s, p) = server();
        let size = open(&mut s, &p, A, 3, "@PARAM/param.pck");
        let expected = pck::param_pck(&p, false);
        assert_eq!(size as usize, expected.len());
        let mut got = Vec::new();
        for _ in 0..100 {
            let r = s.handle(
                A,
                &read_req(Opcode::ReadFile, 3, got.len() as u32, 100),
                0.0,
                &p,
            );
            assert_eq!(r.len(), 1);
            if r[0].nak_error() == Some(NakError::EndOfFile) {
                break;
            }
            assert_eq!(r[0].offset as usize, got.len());
            assert!(r[0].data.len() <= 100);
            got.extend_from_slice(&r[0].data);
        }
        assert_eq!(got, expected);
    }

    #[test]
    fn burst_read_streams_chunks_and_marks_the_last() {
        let (mut s, p) = server();
        let size = open(&mut s, &p, A, 0, "/metadata/parameters.json") as usize;
        assert!(
            size > BURST_PACKETS * 80,
            "file of {size} bytes fits one burst"
        );
        let r = s.handle(A, &read_req(Opcode::BurstReadFile, 0, 0, 80), 0.0, &p);
        assert_eq!(r.len(), BURST_PACKETS);
        assert!(r.iter().all(|m| m.data.len() == 80 && m.seq == 11));
        assert!(r[..BURST_PACKETS - 1].iter().all(|m| !m.burst_complete));
        assert!(r[BURST_PACKETS - 1].burst_complete);
        assert_eq!(r[5].offset, 400);
        // A burst reaching the end stops there, short last chunk marked complete.
        let near_end = (size - 100) as u32;
        let r = s.handle(
            A,
            &read_req(Opcode::BurstReadFile, 0, near_end, 80),
            0.0,
            &p,
        );
        assert_eq!(r.iter().map(|m| m.data.len()).collect::<Vec<_>>(), [80, 20]);
        assert!(r[1].burst_complete);
        let r = s.handle(
            A,
            &read_req(Opcode::BurstReadFile, 0, size as u32, 80),
            0.0,
            &p,
        );
        assert_eq!(nak_of(&r), Some(NakError::EndOfFile));
        let mut whole = Vec::new();
        let mut at = 0;
        for _ in 0..100 {
            let r = s.handle(A, &read_req(Opcode::BurstReadFile, 0, at, 0), 0.0, &p);
            if r[0].opcode == Opcode::Nak {
                break;
            }
            for m in &r {
                whole.extend_from_slice(&m.data);
            }
            at = whole.len() as u32;
        }
        assert_eq!(whole, &s.parameters[..]);
    }

    #[test]
    fn terminate_closes_only_that_session() {
        let (mut s, p) = server();
        open(&mut s, &p, A, 1, "metadata/general.json");
        open(&mut s, &p, B, 1, "metadata/general.json");
        let r = s.handle(A, &req(Opcode::TerminateSession, 1, 0, &[]), 0.0, &p);
        assert_eq!(r[0].opcode, Opcode::Ack);
        let r = s.handle(A, &read_req(Opcode::ReadFile, 1, 0, 10), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::InvalidSession));
        let r = s.handle(B, &read_req(Opcode::ReadFile, 1, 0, 10), 0.0, &p);
        assert_eq!(
            r[0].opcode,
            Opcode::Ack,
            "the other client's session was closed"
        );
        let r = s.handle(A, &req(Opcode::TerminateSession, 1, 0, &[]), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::InvalidSession));
    }

    #[test]
    fn sessions_are_bounded_and_stale_ones_make_room() {
        let (mut s, p) = server();
        for id in 0..MAX_SESSIONS as u8 {
            open(&mut s, &p, A, id, "metadata/general.json");
        }
        let r = s.handle(
            B,
            &req(Opcode::OpenFileRO, 9, 0, b"metadata/general.json"),
            1.0,
            &p,
        );
        assert_eq!(nak_of(&r), Some(NakError::NoSessionsAvailable));
        // Reading keeps session 0 fresh; the other three go stale.
        let r = s.handle(
            A,
            &read_req(Opcode::ReadFile, 0, 0, 10),
            STALE_AFTER - 1.0,
            &p,
        );
        assert_eq!(r[0].opcode, Opcode::Ack);
        let later = STALE_AFTER + 2.0;
        let r = s.handle(
            B,
            &req(Opcode::OpenFileRO, 9, 0, b"metadata/general.json"),
            later,
            &p,
        );
        assert_eq!(r[0].opcode, Opcode::Ack);
        assert_eq!(s.open_sessions(), 2);
        let r = s.handle(A, &read_req(Opcode::ReadFile, 1, 0, 10), later, &p);
        assert_eq!(
            nak_of(&r),
            Some(NakError::InvalidSession),
            "stale session served"
        );
    }

    #[test]
    fn reset_closes_the_askers_sessions_only() {
        let (mut s, p) = server();
        open(&mut s, &p, A, 1, "metadata/general.json");
        open(&mut s, &p, A, 2, "metadata/general.json");
        open(&mut s, &p, B, 1, "metadata/general.json");
        let r = s.handle(A, &req(Opcode::ResetSessions, 0, 0, &[]), 0.0, &p);
        assert_eq!(r[0].opcode, Opcode::Ack);
        assert_eq!(s.open_sessions(), 1);
    }

    #[test]
    fn writes_and_unknown_opcodes_are_refused_per_spec() {
        let (mut s, p) = server();
        for op in [
            Opcode::CreateFile,
            Opcode::WriteFile,
            Opcode::RemoveFile,
            Opcode::CreateDirectory,
            Opcode::RemoveDirectory,
            Opcode::OpenFileWO,
            Opcode::TruncateFile,
            Opcode::Rename,
        ] {
            let r = s.handle(A, &req(op, 0, 0, b"@PARAM/param.pck"), 0.0, &p);
            assert_eq!(nak_of(&r), Some(NakError::FileProtected), "{op:?}");
            assert_eq!(r[0].req_opcode, op);
        }
        for op in [
            Opcode::ListDirectoryWithTime,
            Opcode::Unknown(77),
            Opcode::Ack,
        ] {
            let r = s.handle(A, &req(op, 0, 0, b"/"), 0.0, &p);
            assert_eq!(nak_of(&r), Some(NakError::UnknownCommand), "{op:?}");
        }
        let r = s.handle(A, &req(Opcode::OpenFileRO, 0, 0, b"/etc/passwd"), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::FileNotFound));
        let r = s.handle(A, &req(Opcode::OpenFileRO, 0, 0, b"metadata"), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::Fail));
        let r = s.handle(A, &req(Opcode::OpenFileRO, 0, 0, &[0xff, 0xfe]), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::FileNotFound));
        assert_eq!(s.open_sessions(), 0);
    }

    #[test]
    fn crc_of_a_file_matches_the_one_announced() {
        let (mut s, p) = server();
        let r = s.handle(
            A,
            &req(Opcode::CalcFileCRC32, 0, 0, b"metadata/general.json"),
            0.0,
            &p,
        );
        assert_eq!(r[0].data, s.general_metadata().0.to_le_bytes());
        let (_, uri) = s.general_metadata();
        assert_eq!(uri, "mftp://metadata/general.json");
    }

    #[test]
    fn param_pck_snapshot_is_taken_at_open() {
        let (mut s, mut p) = server();
        open(&mut s, &p, A, 0, "@PARAM/param.pck?withdefaults=1");
        let before = pck::param_pck(&p, true);
        let i = p.index_of("FS_GCS_TIMEOUT").expect("exists");
        p.set(i, 42.0).expect("accepted");
        let r = s.handle(A, &read_req(Opcode::ReadFile, 0, 0, 239), 0.0, &p);
        assert_eq!(r[0].data, before[..before.len().min(MAX_DATA)]);
        assert_eq!(&r[0].data[..2], &[0x1c, 0x67]);
    }
}
