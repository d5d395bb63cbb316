//! Downloading a vehicle's parameter metadata as QGroundControl does: REQUEST_MESSAGE
//! (COMPONENT_METADATA) gives the `mftp://` URI and CRC of `general.json`; MAVLink FTP
//! (OpenFileRO, ReadFile, TerminateSession) fetches it; its parameter entry names the
//! parameter file, fetched the same way. CRCs are checked; JSON is parsed with the schema
//! shared with the vehicle ([`heli_protocol::metadata`]).
//!
//! One FTP request is in flight at a time; an unanswered one is sent again with the same
//! `seq` (the vehicle's reads and re-opens are idempotent) under the [`Retry`] policy, and
//! every file is bounded by [`MAX_FILE`] bytes. A vehicle that refuses the request, NAKs a
//! file or never answers ends the transaction with an error saying so.

use heli_protocol::MavMessage;
use heli_protocol::dialect::{COMMAND_LONG_DATA, FILE_TRANSFER_PROTOCOL_DATA, MavCmd, MavResult};
use heli_protocol::ftp::{FtpMessage, MAX_DATA, NakError, Opcode, crc32};
use heli_protocol::mavlink::MessageData;
use heli_protocol::metadata::{GeneralMetadata, ParameterMetadata, mftp_path};

use super::tx::{Exchange, Out, Peer, Retrier, Retry, Retrying, Step, Success, TxError};

/// Largest metadata file accepted, bytes.
pub const MAX_FILE: usize = 1 << 20;
/// COMPONENT_METADATA's message id.
const COMPONENT_METADATA: u32 = heli_protocol::dialect::COMPONENT_METADATA_DATA::ID;
/// Session id asked for (the vehicle's ACK decides).
const SESSION: u8 = 1;
/// The kind no two of which run at once with one vehicle.
pub const KIND: &str = "metadata download";

#[derive(Debug, Clone, PartialEq)]
struct Target {
    path: String,
    crc: Option<u32>,
    general: bool,
}

#[derive(Debug, Clone, PartialEq)]
enum Stage {
    Locate,
    Open(Target),
    Read {
        file: Target,
        size: usize,
        data: Vec<u8>,
    },
}

/// The transaction: metadata of one vehicle.
#[derive(Debug)]
pub struct MetadataTx {
    peer: Peer,
    stage: Stage,
    seq: u16,
    session: u8,
    pending: Option<MavMessage>,
    /// A new request went out since the last message: the attempts count afresh.
    progressed: bool,
}

impl MetadataTx {
    /// Fetch the parameter metadata of `peer`; `retry` bounds each request.
    pub fn new(peer: Peer, retry: Retry) -> Retrying<Self> {
        let tx = MetadataTx {
            peer,
            stage: Stage::Locate,
            seq: 0,
            session: SESSION,
            pending: None,
            progressed: false,
        };
        Retrying::new(tx, retry)
    }

    fn refused(&self, result: String) -> TxError {
        TxError::Refused {
            what: self.what(),
            sysid: self.peer.system,
            result,
            reason: None,
        }
    }

    fn send(&mut self, msg: MavMessage, _now: f64, out: &mut Vec<MavMessage>) {
        out.push(msg.clone());
        self.pending = Some(msg);
        self.progressed = true;
    }

    fn ftp(&mut self, opcode: Opcode, offset: u32, data: Vec<u8>, size: Option<u8>) -> MavMessage {
        self.seq = self.seq.wrapping_add(1);
        let mut r = FtpMessage::request(self.seq, self.session, opcode, offset, data);
        if let Some(s) = size {
            r.size = s;
        }
        MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: self.peer.system,
            target_component: self.peer.component,
            payload: r.encode(),
        })
    }

    fn open(&mut self, file: Target, now: f64, out: &mut Vec<MavMessage>) {
        let msg = self.ftp(Opcode::OpenFileRO, 0, file.path.clone().into_bytes(), None);
        self.stage = Stage::Open(file);
        self.send(msg, now, out);
    }

    fn read_next(&mut self, at: usize, now: f64, out: &mut Vec<MavMessage>) {
        let msg = self.ftp(
            Opcode::ReadFile,
            at as u32,
            Vec::new(),
            Some(MAX_DATA as u8),
        );
        self.send(msg, now, out);
    }

    /// A whole file arrived: check it and go on (general.json) or finish (parameters).
    fn file_done(
        &mut self,
        file: Target,
        data: Vec<u8>,
        now: f64,
        out: &mut Vec<MavMessage>,
    ) -> Step {
        // The session is closed without waiting for the answer: nothing depends on it.
        out.push(self.ftp(Opcode::TerminateSession, 0, Vec::new(), None));
        if let Some(want) = file.crc
            && crc32(0, &data) != want
        {
            return Some(Err(self.refused(format!(
                "{}: CRC {:#010x}, announced {want:#010x}",
                file.path,
                crc32(0, &data)
            ))));
        }
        if file.general {
            let general: GeneralMetadata = match serde_json::from_slice(&data) {
                Ok(g) => g,
                Err(e) => return Some(Err(self.refused(format!("{}: {e}", file.path)))),
            };
            let Some(entry) = general.metadata_types.iter().find(|m| {
                m.kind == heli_protocol::metadata::TYPE_PARAMETER && mftp_path(&m.uri).is_some()
            }) else {
                return Some(Err(self.refused(
                    "general metadata lists no parameter file on the vehicle".into(),
                )));
            };
            let next = Target {
                path: mftp_path(&entry.uri).unwrap_or_default().to_string(),
                crc: entry.file_crc,
                general: false,
            };
            self.open(next, now, out);
            return None;
        }
        match serde_json::from_slice::<ParameterMetadata>(&data) {
            Ok(m) => Some(Ok(Success::Metadata(m))),
            Err(e) => Some(Err(self.refused(format!("{}: {e}", file.path)))),
        }
    }

    fn on_ftp(&mut self, reply: FtpMessage, now: f64, out: &mut Vec<MavMessage>) -> Step {
        if reply.seq != self.seq.wrapping_add(1) {
            return None; // an answer to an earlier send, already handled
        }
        let nak = reply.nak_error();
        match std::mem::replace(&mut self.stage, Stage::Locate) {
            Stage::Locate => None,
            Stage::Open(file) => {
                if reply.opcode != Opcode::Ack || reply.data.len() < 4 {
                    return Some(Err(self.refused(format!("open {}: {nak:?}", file.path))));
                }
                let size = u32::from_le_bytes([
                    reply.data[0],
                    reply.data[1],
                    reply.data[2],
                    reply.data[3],
                ]) as usize;
                if size > MAX_FILE {
                    return Some(Err(
                        self.refused(format!("{}: {size} bytes is too large", file.path))
                    ));
                }
                self.session = reply.session;
                self.stage = Stage::Read {
                    file,
                    size,
                    data: Vec::with_capacity(size),
                };
                self.read_next(0, now, out);
                None
            }
            Stage::Read {
                file,
                size,
                mut data,
            } => {
                if nak == Some(NakError::EndOfFile)
                    || (reply.opcode == Opcode::Ack && reply.data.is_empty())
                {
                    if data.len() != size {
                        return Some(Err(self.refused(format!(
                            "{}: ended after {} of {size} bytes",
                            file.path,
                            data.len()
                        ))));
                    }
                    return self.file_done(file, data, now, out);
                }
                if reply.opcode != Opcode::Ack || reply.offset as usize != data.len() {
                    return Some(Err(self.refused(format!("read {}: {nak:?}", file.path))));
                }
                data.extend_from_slice(&reply.data);
                if data.len() > size {
                    return Some(Err(self.refused(format!(
                        "{}: more than the {size} bytes announced",
                        file.path
                    ))));
                }
                if data.len() == size {
                    return self.file_done(file, data, now, out);
                }
                let at = data.len();
                self.stage = Stage::Read { file, size, data };
                self.read_next(at, now, out);
                None
            }
        }
    }
}

impl Exchange for MetadataTx {
    fn what(&self) -> String {
        "parameter metadata".into()
    }

    fn exclusive_kind(&self) -> Option<&'static str> {
        Some(KIND)
    }

    fn sysid(&self) -> u8 {
        self.peer.system
    }

    fn first(&mut self, out: &mut Out) {
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: COMPONENT_METADATA as f32,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            param5: 0.0,
            param6: 0.0,
            param7: 0.0,
            command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
            target_system: self.peer.system,
            target_component: self.peer.component,
            confirmation: 0,
        });
        self.send(msg, 0.0, out);
        self.progressed = false;
    }

    fn on_message(&mut self, msg: &MavMessage, now: f64, rt: &mut Retrier, out: &mut Out) -> Step {
        let step = self.answer(msg, now, out);
        if std::mem::take(&mut self.progressed) {
            rt.progress(now);
        }
        step
    }

    fn resend(&mut self, _send: u32, out: &mut Out) {
        out.extend(self.pending.clone());
    }
}

impl MetadataTx {
    fn answer(&mut self, msg: &MavMessage, now: f64, out: &mut Vec<MavMessage>) -> Step {
        match msg {
            MavMessage::COMMAND_ACK(a)
                if a.command == MavCmd::MAV_CMD_REQUEST_MESSAGE
                    && self.stage == Stage::Locate
                    && a.result != MavResult::MAV_RESULT_ACCEPTED =>
            {
                Some(Err(self.refused(format!("{:?}", a.result))))
            }
            MavMessage::COMPONENT_METADATA(m) if self.stage == Stage::Locate => {
                let uri = m.uri.to_str().unwrap_or_default();
                let Some(path) = mftp_path(uri) else {
                    return Some(Err(self.refused(format!(
                        "general metadata at {uri:?}, not on the vehicle"
                    ))));
                };
                let file = Target {
                    path: path.to_string(),
                    crc: Some(m.file_crc),
                    general: true,
                };
                self.open(file, now, out);
                None
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => match FtpMessage::decode(&f.payload) {
                Ok(reply) => self.on_ftp(reply, now, out),
                Err(_) => None,
            },
            _ => None,
        }
    }
}

/// A vehicle's side of the download, for tests here and in the TUI: answers
/// REQUEST_MESSAGE(COMPONENT_METADATA) and FTP OpenFileRO/ReadFile (100-byte chunks) from
/// in-memory files, general.json generated with the right CRC of the parameter file.
/// Replies are addressed to the conventional ground-station ids (255/190).
#[cfg(test)]
#[derive(Debug)]
pub(crate) struct FakeVehicle {
    files: Vec<(String, Vec<u8>)>,
    open: Option<usize>,
    /// Announced CRC of general.json is XORed with this (0: correct).
    pub crc_error: u32,
}

#[cfg(test)]
impl FakeVehicle {
    /// Serving this parameter metadata JSON.
    pub(crate) fn new(params_json: &str) -> Self {
        let p = params_json.as_bytes().to_vec();
        let general = format!(
            r#"{{"version":1,"metadataTypes":[{{"type":1,"uri":"mftp://metadata/parameters.json","fileCrc":{}}}]}}"#,
            crc32(0, &p)
        );
        FakeVehicle {
            files: vec![
                ("metadata/general.json".into(), general.into_bytes()),
                ("metadata/parameters.json".into(), p),
            ],
            open: None,
            crc_error: 0,
        }
    }

    /// The answer to `msg`, if it is one of the requests served.
    pub(crate) fn answer(&mut self, msg: &MavMessage) -> Option<MavMessage> {
        if let MavMessage::COMMAND_LONG(c) = msg
            && c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE
            && c.param1 == COMPONENT_METADATA as f32
        {
            return Some(MavMessage::COMPONENT_METADATA(
                heli_protocol::dialect::COMPONENT_METADATA_DATA {
                    time_boot_ms: 0,
                    file_crc: crc32(0, &self.files[0].1) ^ self.crc_error,
                    uri: "mftp://metadata/general.json".into(),
                },
            ));
        }
        let MavMessage::FILE_TRANSFER_PROTOCOL(f) = msg else {
            return None;
        };
        let req = FtpMessage::decode(&f.payload).ok()?;
        let reply = match req.opcode {
            Opcode::OpenFileRO => match self
                .files
                .iter()
                .position(|(p, _)| Some(p.as_str()) == req.path())
            {
                Some(i) => {
                    self.open = Some(i);
                    req.ack((self.files[i].1.len() as u32).to_le_bytes().to_vec())
                }
                None => req.nak(NakError::FileNotFound),
            },
            Opcode::ReadFile => match self.open {
                None => req.nak(NakError::InvalidSession),
                Some(i) => {
                    let d = &self.files[i].1;
                    let at = req.offset as usize;
                    if at >= d.len() {
                        req.nak(NakError::EndOfFile)
                    } else {
                        req.ack(d[at..(at + 100).min(d.len())].to_vec())
                    }
                }
            },
            _ => req.ack(Vec::new()),
        };
        Some(MavMessage::FILE_TRANSFER_PROTOCOL(
            FILE_TRANSFER_PROTOCOL_DATA {
                payload: reply.encode(),
                target_network: 0,
                target_system: heli_protocol::ids::GCS_SYSTEM_ID,
                target_component: heli_protocol::ids::GCS_COMPONENT_ID,
            },
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tx::Transaction;
    use heli_protocol::dialect::COMMAND_ACK_DATA;

    const PEER: Peer = Peer::VEHICLE;
    const RETRY: Retry = Retry {
        interval: 1.0,
        attempts: 3,
    };
    const PARAMS: &str = r#"{"version":1,"parameters":[{"name":"REF_WN","type":"Float","shortDesc":"omega_n","units":"rad/s","min":0.1,"max":50}]}"#;

    /// Run `tx` against `v`, dropping every `drop_every`-th message it sends (0: none).
    fn run(tx: &mut Retrying<MetadataTx>, v: &mut FakeVehicle, drop_every: usize) -> Step {
        let mut out = Vec::new();
        tx.start(0.0, &mut out);
        let mut now = 0.0;
        let mut n = 0;
        for _ in 0..10_000 {
            let sent = std::mem::take(&mut out);
            if sent.is_empty() {
                now += 1.0;
                if let Some(step) = tx.on_tick(now, &mut out) {
                    return Some(step);
                }
                continue;
            }
            for m in sent {
                n += 1;
                if drop_every > 0 && n % drop_every == 0 {
                    continue;
                }
                if let Some(r) = v.answer(&m)
                    && let Some(step) = tx.on_message(&r, now, &mut out)
                {
                    return Some(step);
                }
            }
        }
        panic!("no end");
    }

    #[test]
    fn downloads_general_then_parameter_file_with_crcs() {
        let mut tx = MetadataTx::new(PEER, RETRY);
        let step = run(&mut tx, &mut FakeVehicle::new(PARAMS), 0);
        let Some(Ok(Success::Metadata(m))) = step else {
            panic!("{step:?}")
        };
        assert_eq!(m.parameters[0].units, "rad/s");
    }

    #[test]
    fn lost_ftp_answers_are_asked_again() {
        let mut tx = MetadataTx::new(PEER, RETRY);
        let step = run(&mut tx, &mut FakeVehicle::new(PARAMS), 3);
        assert!(matches!(step, Some(Ok(Success::Metadata(_)))), "{step:?}");
    }

    #[test]
    fn crc_mismatch_is_an_error_not_metadata() {
        let mut v = FakeVehicle::new(PARAMS);
        v.crc_error = 1;
        let mut tx = MetadataTx::new(PEER, RETRY);
        let step = run(&mut tx, &mut v, 0);
        assert!(
            matches!(&step, Some(Err(TxError::Refused { result, .. })) if result.contains("CRC")),
            "{step:?}"
        );
    }
    #[test]
    fn vehicle_without_metadata_refuses_or_times_out() {
        let mut tx = MetadataTx::new(PEER, RETRY);
        let mut out = Vec::new();
        tx.start(0.0, &mut out);
        let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
            result: MavResult::MAV_RESULT_DENIED,
            ..Default::default()
        });
        assert!(matches!(
            tx.on_message(&ack, 0.1, &mut out),
            Some(Err(TxError::Refused { .. }))
        ));
        let mut silent = MetadataTx::new(PEER, RETRY);
        silent.start(0.0, &mut out);
        let mut step = None;
        for t in 1..10 {
            step = step.or(silent.on_tick(f64::from(t), &mut out));
        }
        assert!(
            matches!(step, Some(Err(TxError::Timeout { attempts: 3, .. }))),
            "{step:?}"
        );
    }
}
