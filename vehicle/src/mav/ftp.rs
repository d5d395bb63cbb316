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

    /// Number of open sessions (the tests' check of the session bound).
    #[cfg(test)]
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
        let mut out: Vec<FtpMessage> = Vec::new();
        let mut at = start;
        while out.len() < packets && at < file.len() {
            let end = (at + chunk).min(file.len());
            let mut m = req.ack(file[at..end].to_vec());
            m.offset = at as u32;
            // A burst's packets are numbered on from the request's seq + 1, as PX4, ArduPilot
            // and MAVSDK's servers do: MAVSDK's client drops a packet repeating the previous
            // seq as a duplicate, so with one seq for all it kept one packet per burst and
            // asked again after its timeout (239 bytes per 0.5 s).
            m.seq = req.seq.wrapping_add(1).wrapping_add(out.len() as u16);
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

impl super::ProtocolMachine {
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
#[path = "ftp_tests.rs"]
mod tests;
