//! The link's pure core: datagrams in → messages for the state machine (plus tlog records);
//! outbound messages in → datagrams to send (plus tlog records). No sockets, no clocks: the
//! driver passes `now` (for peer timeouts) and the wall-clock time in µs (for signing
//! timestamps and tlog records).
//!
//! Receive pipeline for each frame of a datagram: framing ([`parse_datagram`]) → signing rule
//! ([`admit`]) → peer table → addressing filter → decode check. Each drop is counted in
//! [`LinkStats`] under the first rule that refused it.

use std::net::SocketAddr;
use std::time::Instant;

use heli_protocol::enum_repair::repair_enum;
use heli_protocol::mavlink::Message;
use heli_protocol::signing::{Admission, DropReason, Verifier, admit, signing_timestamp};
use heli_protocol::tlog::never_log;
use heli_protocol::{
    DecodeError, Encoder, Frame, Outbound, SigningKey, parse_datagram, raw_command_id,
    raw_mission_item, tlog_record,
};

use super::peers::{PeerId, PeerTable};
use super::{Destination, Endpoint, Inbound, InboundMessage, LinkConfig, LinkStats};

/// What to do with a datagram's worth of work.
#[derive(Debug, Default)]
pub struct Received {
    /// Messages for the state machine, in arrival order.
    pub inbound: Vec<Inbound>,
    /// `.tlog` records of every admitted frame (except SETUP_SIGNING, which holds the key).
    pub tlog: Vec<Vec<u8>>,
}

/// One datagram to put on the wire.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Datagram {
    /// Endpoint (socket) index.
    pub endpoint: usize,
    /// Destination address.
    pub addr: SocketAddr,
    /// The frame.
    pub bytes: Vec<u8>,
}

/// Everything one `send` produces.
#[derive(Debug, Default)]
pub struct Planned {
    /// One datagram per destination.
    pub datagrams: Vec<Datagram>,
    /// The `.tlog` record (once per send, however many destinations), if anything is sent.
    pub tlog: Option<Vec<u8>>,
}

/// Whether a message with target fields is for us: target system 0 or ours, and where there is
/// a target component, 0 or ours. Messages without target fields (HEARTBEAT, TIMESYNC, ...) are
/// for everyone.
pub fn addressed_to(
    target_system: Option<u8>,
    target_component: Option<u8>,
    system_id: u8,
    component_id: u8,
) -> bool {
    let ok = |t: Option<u8>, ours: u8| t.is_none_or(|t| t == 0 || t == ours);
    ok(target_system, system_id) && ok(target_component, component_id)
}

/// The link's state apart from its sockets.
#[derive(Debug)]
pub struct LinkCore {
    system_id: u8,
    component_id: u8,
    /// udpout endpoints' indices (their datagrams come from the configured target).
    udpout: Vec<bool>,
    key: Option<SigningKey>,
    verifier: Verifier,
    encoders: Vec<Encoder>,
    peers: PeerTable,
    stats: LinkStats,
}

impl LinkCore {
    /// A core for `cfg.endpoints` (in order: endpoint index = position).
    pub fn new(cfg: &LinkConfig) -> LinkCore {
        let targets: Vec<(usize, SocketAddr)> = cfg
            .endpoints
            .iter()
            .enumerate()
            .filter_map(|(i, e)| match e {
                Endpoint::UdpOut(a) => Some((i, *a)),
                Endpoint::UdpIn(_) => None,
            })
            .collect();
        let mut core = LinkCore {
            system_id: cfg.system_id,
            component_id: cfg.component_id,
            udpout: cfg
                .endpoints
                .iter()
                .map(|e| matches!(e, Endpoint::UdpOut(_)))
                .collect(),
            key: None,
            verifier: Verifier::new(),
            encoders: cfg
                .endpoints
                .iter()
                .map(|_| Encoder::new(cfg.system_id, cfg.component_id))
                .collect(),
            peers: PeerTable::new(&targets, cfg.peer_timeout),
            stats: LinkStats::default(),
        };
        core.set_signing(cfg.signing.clone());
        core
    }

    /// Counters so far.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The peer table (read-only).
    pub fn peers(&self) -> &PeerTable {
        &self.peers
    }

    /// Whether a signing key is set.
    pub fn signing(&self) -> bool {
        self.key.is_some()
    }

    /// Set or clear the signing key. Streams and peers' authentication belong to the old key
    /// and are forgotten; outgoing frames are signed from the next one on, on link id =
    /// endpoint index.
    pub fn set_signing(&mut self, key: Option<SigningKey>) {
        for (i, enc) in self.encoders.iter_mut().enumerate() {
            enc.set_signing(key.clone(), i as u8);
        }
        self.verifier.reset();
        self.peers.clear_authentication();
        self.key = key;
    }

    /// Forget silent peers.
    pub fn expire(&mut self, now: Instant) {
        self.peers.expire(now);
    }

    /// Peers forgotten since the last call (see [`PeerTable::take_forgotten`]).
    pub fn take_forgotten(&mut self) -> Vec<PeerId> {
        self.peers.take_forgotten()
    }

    /// Process one datagram that arrived on `endpoint` from `from`.
    pub fn on_datagram(
        &mut self,
        endpoint: usize,
        from: SocketAddr,
        datagram: &[u8],
        now: Instant,
        unix_time_us: u64,
    ) -> Received {
        self.stats.datagrams += 1;
        let mut out = Received::default();
        for parsed in parse_datagram(datagram) {
            match parsed {
                Ok(frame) => self.on_frame(endpoint, from, frame, now, unix_time_us, &mut out),
                Err(_) => self.stats.dropped_garbage += 1,
            }
        }
        out
    }

    fn on_frame(
        &mut self,
        endpoint: usize,
        from: SocketAddr,
        frame: Frame,
        now: Instant,
        unix_time_us: u64,
        out: &mut Received,
    ) {
        let authenticated = match admit(
            self.key.as_ref(),
            &mut self.verifier,
            &frame,
            signing_timestamp(unix_time_us),
        ) {
            Admission::Accept { authenticated } => authenticated,
            Admission::Drop(DropReason::Unsigned) => {
                self.stats.dropped_unsigned += 1;
                return;
            }
            Admission::Drop(DropReason::BadSignature(_)) => {
                self.stats.dropped_bad_signature += 1;
                return;
            }
        };
        if !never_log(frame.msg_id) {
            out.tlog.push(tlog_record(unix_time_us, &frame.raw));
        }
        let peer = match self.udpout.get(endpoint) {
            Some(true) => match self.peers.target_of(endpoint) {
                Some(id) => id,
                None => return,
            },
            _ => match self.peers.heard(endpoint, from, now, authenticated) {
                Some(id) => id,
                None => {
                    // Table full of ground stations being served: see peers' admission rule.
                    self.stats.refused_peers += 1;
                    return;
                }
            },
        };
        if frame.header.system_id == u32::from(self.system_id)
            && frame.header.component_id == self.component_id
        {
            // Our own frames echoed back (a router looping them): never act on them.
            self.stats.dropped_other_target += 1;
            return;
        }
        let message = match frame.message {
            Ok(m) => {
                if !addressed_to(
                    m.target_system_id(),
                    m.target_component_id(),
                    self.system_id,
                    self.component_id,
                ) {
                    self.stats.dropped_other_target += 1;
                    return;
                }
                InboundMessage::Known(m)
            }
            // A payload of impossible length is not that message at all: never executed,
            // never answered.
            Err(DecodeError::BadLength { .. }) => {
                self.stats.dropped_undecodable += 1;
                return;
            }
            // A command the dialect cannot decode (unknown MAV_CMD, or an unknown MAV_FRAME
            // in COMMAND_INT) still deserves its COMMAND_ACK: hand over its raw id.
            Err(_) => match raw_command_id(frame.msg_id, frame.payload()) {
                Some(c) => {
                    if !addressed_to(
                        Some(c.target_system),
                        Some(c.target_component),
                        self.system_id,
                        self.component_id,
                    ) {
                        self.stats.dropped_other_target += 1;
                        return;
                    }
                    InboundMessage::UnknownCommand {
                        command: c.command,
                        target_system: c.target_system,
                        target_component: c.target_component,
                    }
                }
                // A mission item with an unknown MAV_CMD or MAV_FRAME: the upload it belongs
                // to must be refused with MAV_MISSION_UNSUPPORTED, not left to time out.
                None => match raw_mission_item(frame.msg_id, frame.payload()) {
                    Some(i) => {
                        if !addressed_to(
                            Some(i.target_system),
                            Some(i.target_component),
                            self.system_id,
                            self.component_id,
                        ) {
                            self.stats.dropped_other_target += 1;
                            return;
                        }
                        InboundMessage::UndecodableMissionItem {
                            seq: i.seq,
                            command: i.command,
                            mission_type: i.mission_type,
                        }
                    }
                    // PARAM_SET / mission requests with an undefined param_type or mission_type
                    // still deserve their PARAM_VALUE or MISSION_ACK.
                    None => match repair_enum(frame.version, frame.msg_id, frame.payload()) {
                        Some((m, value)) => {
                            if !addressed_to(
                                m.target_system_id(),
                                m.target_component_id(),
                                self.system_id,
                                self.component_id,
                            ) {
                                self.stats.dropped_other_target += 1;
                                return;
                            }
                            InboundMessage::InvalidEnum { message: m, value }
                        }
                        None => {
                            self.stats.dropped_undecodable += 1;
                            return;
                        }
                    },
                },
            },
        };
        self.stats.received += 1;
        out.inbound.push(Inbound {
            peer,
            header: frame.header,
            message,
            signed: authenticated,
        });
    }

    /// Plan sending `out` to `dest`: one MAVLink 2 frame per allowed destination, each with
    /// that destination's next sequence number.
    pub fn plan_send(&mut self, dest: Destination, out: &Outbound, unix_time_us: u64) -> Planned {
        let signing = self.key.is_some();
        let ids: Vec<PeerId> = match &dest {
            Destination::All => self.peers.allowed(signing).map(|p| p.id).collect(),
            Destination::AllExcept(except) => self
                .peers
                .allowed(signing)
                .map(|p| p.id)
                .filter(|id| !except.contains(id))
                .collect(),
            Destination::Peer(id) => self
                .peers
                .get(*id)
                .filter(|p| !signing || p.authenticated)
                .map(|p| vec![p.id])
                .unwrap_or_default(),
        };
        if ids.is_empty() {
            if matches!(dest, Destination::Peer(_)) {
                self.stats.dropped_no_peer += 1;
            }
            return Planned::default();
        }
        let mut planned = Planned::default();
        for id in ids {
            let (Some(peer), Some(seq)) = (self.peers.get(id).copied(), self.peers.next_seq(id))
            else {
                continue;
            };
            let Some(encoder) = self.encoders.get_mut(peer.endpoint) else {
                continue;
            };
            match encoder.encode(out, seq, unix_time_us) {
                Ok(bytes) => {
                    if planned.tlog.is_none() && !never_log(out.message_id()) {
                        planned.tlog = Some(tlog_record(unix_time_us, &bytes));
                    }
                    planned.datagrams.push(Datagram {
                        endpoint: peer.endpoint,
                        addr: peer.addr,
                        bytes,
                    });
                }
                Err(e) => {
                    tracing::warn!("not sent: {e}");
                    self.stats.encode_errors += 1;
                    return Planned::default();
                }
            }
        }
        planned
    }

    /// Count a datagram as sent (or failed) once the driver has tried.
    pub fn sent(&mut self, ok: bool) {
        if ok {
            self.stats.sent += 1;
        } else {
            self.stats.send_errors += 1;
        }
    }
}
