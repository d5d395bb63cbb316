//! The link's pure core: datagrams in → messages for the state machine (plus tlog records);
//! outbound messages in → datagrams to send (plus tlog records). No sockets, no clocks: the
//! driver passes `now` (for peer timeouts) and the wall-clock time in µs (for signing
//! timestamps and tlog records).
//!
//! Receive pipeline for each frame of a datagram: framing ([`parse_datagram`]) → signing rule
//! ([`admit_allowing`] with the role's unsigned allow-list) → `.tlog` record (only when a log
//! is open) → peer table → for the vehicle: echo and addressing filter, decode check and
//! repair. Each drop is counted in [`LinkStats`] under the first rule that refused it.

use std::net::SocketAddr;
use std::time::Instant;

use crate::enum_repair::repair_enum;
use crate::mavlink::Message;
use crate::signing::{Admission, DropReason, Verifier, admit_allowing, signing_timestamp};
use crate::tlog::{append_tlog_record, never_log};
use crate::{
    DecodeError, Encoder, Frame, Outbound, SigningKey, parse_datagram, raw_command_id,
    raw_mission_item,
};

use super::peers::{PeerId, PeerTable};
use super::{
    Destination, Inbound, InboundMessage, LinkConfig, LinkStats, MAX_REFUSED_QUEUE, Refusal,
    Refused, Role,
};
use crate::endpoint::Endpoint;

/// What the link admitted from received datagrams: the messages for the state machine and
/// their `.tlog` records.
#[derive(Debug, Default)]
pub struct Admitted {
    /// Messages for the state machine, in arrival order.
    pub inbound: Vec<Inbound>,
    /// `.tlog` records of every admitted frame (except SETUP_SIGNING, which holds the key),
    /// back to back, as they go into the file; empty when the config has no log.
    pub tlog: Vec<u8>,
    /// How many records `tlog` holds.
    pub tlog_records: u64,
}

impl Admitted {
    /// Empty it, keeping its buffers.
    pub fn clear(&mut self) {
        self.inbound.clear();
        self.tlog.clear();
        self.tlog_records = 0;
    }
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

/// What one send produces, in buffers reused from send to send ([`LinkCore::plan_send_into`];
/// [`Planned`] is the same as owned values).
#[derive(Debug, Default)]
pub struct PlanBuf {
    /// Every destination's frame, back to back.
    bytes: Vec<u8>,
    /// Endpoint, address and the frame's range in `bytes`, one per destination.
    sends: Vec<(usize, SocketAddr, std::ops::Range<usize>)>,
    /// The `.tlog` record; empty when there is none.
    tlog: Vec<u8>,
}

/// One datagram of a [`PlanBuf`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DatagramRef<'a> {
    /// Endpoint (socket) index.
    pub endpoint: usize,
    /// Destination address.
    pub addr: SocketAddr,
    /// The frame.
    pub bytes: &'a [u8],
}

impl PlanBuf {
    /// Empty it, keeping its buffers.
    pub fn clear(&mut self) {
        self.bytes.clear();
        self.sends.clear();
        self.tlog.clear();
    }

    /// One datagram per destination, in order.
    pub fn datagrams(&self) -> impl ExactSizeIterator<Item = DatagramRef<'_>> {
        self.sends.iter().map(|(endpoint, addr, r)| DatagramRef {
            endpoint: *endpoint,
            addr: *addr,
            bytes: &self.bytes[r.clone()],
        })
    }

    /// The `.tlog` record, if one was built.
    pub fn tlog(&self) -> Option<&[u8]> {
        (!self.tlog.is_empty()).then_some(&self.tlog[..])
    }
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

/// A message's target system and component, where it has them.
type Target = (Option<u8>, Option<u8>);

/// A frame the dialect could not decode that still deserves an answer, with its target ids.
fn repair(msg_id: u32, frame: &Frame) -> Option<(InboundMessage, Target)> {
    let payload = frame.payload();
    // A command the dialect cannot decode (unknown MAV_CMD, or an unknown MAV_FRAME in
    // COMMAND_INT) still deserves its COMMAND_ACK: hand over its raw id.
    let command = raw_command_id(msg_id, payload).map(|c| {
        let (target_system, target_component) = (c.target_system, c.target_component);
        let command = c.command;
        let m = InboundMessage::UnknownCommand {
            command,
            target_system,
            target_component,
        };
        (m, (target_system, target_component))
    });
    // A mission item with an unknown MAV_CMD or MAV_FRAME: the upload it belongs to must be
    // refused with MAV_MISSION_UNSUPPORTED, not left to time out.
    let item = || {
        raw_mission_item(msg_id, payload).map(|i| {
            let (seq, command, mission_type) = (i.seq, i.command, i.mission_type);
            let m = InboundMessage::UndecodableMissionItem {
                seq,
                command,
                mission_type,
            };
            (m, (i.target_system, i.target_component))
        })
    };
    if let Some((message, (system, component))) = command.or_else(item) {
        return Some((message, (Some(system), Some(component))));
    }
    // PARAM_SET / mission requests with an undefined param_type or mission_type still deserve
    // their PARAM_VALUE or MISSION_ACK.
    let (m, value) = repair_enum(frame.version, msg_id, payload)?;
    let target = (m.target_system_id(), m.target_component_id());
    Some((InboundMessage::InvalidEnum { message: m, value }, target))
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
    role: Role,
    /// Whether `.tlog` records are wanted (a log is open); without one none are built.
    logging: bool,
    refused: Vec<Refused>,
    /// Scratch list of a send's destinations.
    send_ids: Vec<PeerId>,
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
            role: cfg.role,
            logging: cfg.tlog.is_some(),
            refused: Vec::new(),
            send_ids: Vec::new(),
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

    /// Whether a message to [`Destination::All`] would reach anyone: a udpout target, or a
    /// remembered udpin peer (under signing: an authenticated one).
    pub fn has_audience(&self) -> bool {
        self.peers.allowed(self.key.is_some()).next().is_some()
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
    ) -> Admitted {
        let mut out = Admitted::default();
        self.receive_into(endpoint, from, datagram, now, unix_time_us, &mut out);
        out
    }

    /// [`LinkCore::on_datagram`] appending to `out`, so a driver reuses one [`Admitted`]'s
    /// buffers for every datagram (take what it needs, then [`Admitted::clear`]).
    pub fn receive_into(
        &mut self,
        endpoint: usize,
        from: SocketAddr,
        datagram: &[u8],
        now: Instant,
        unix_time_us: u64,
        out: &mut Admitted,
    ) {
        self.stats.datagrams += 1;
        for parsed in parse_datagram(datagram) {
            match parsed {
                Ok(frame) => self.on_frame(endpoint, from, frame, now, unix_time_us, out),
                Err(_) => self.stats.dropped_garbage += 1,
            }
        }
    }

    fn on_frame(
        &mut self,
        endpoint: usize,
        from: SocketAddr,
        frame: Frame,
        now: Instant,
        unix_time_us: u64,
        out: &mut Admitted,
    ) {
        let authenticated = match admit_allowing(
            self.key.as_ref(),
            &mut self.verifier,
            &frame,
            signing_timestamp(unix_time_us),
            self.role.unsigned_allowed(),
        ) {
            Admission::Accept { authenticated } => authenticated,
            Admission::Drop(reason) => {
                let refusal = match reason {
                    DropReason::Unsigned => {
                        self.stats.dropped_unsigned += 1;
                        Refusal::Unsigned
                    }
                    DropReason::BadSignature(_) => {
                        self.stats.dropped_bad_signature += 1;
                        Refusal::BadSignature
                    }
                };
                if self.role == Role::GroundStation && self.refused.len() < MAX_REFUSED_QUEUE {
                    self.refused.push(Refused {
                        header: frame.header,
                        msg_id: frame.msg_id,
                        refusal,
                    });
                }
                return;
            }
        };
        // Recorded before the peer table decides, so frames of refused peers are in the log too.
        if self.logging && !never_log(frame.msg_id) {
            append_tlog_record(&mut out.tlog, unix_time_us, &frame.raw);
            out.tlog_records += 1;
        }
        let peer = match self.udpout.get(endpoint) {
            Some(true) => match self.peers.target_of(endpoint) {
                Some(id) => id,
                None => return,
            },
            _ => match self.peers.heard(endpoint, from, now, authenticated) {
                Some(id) => id,
                None => {
                    // Table full of peers being served: see peers' admission rule.
                    self.stats.refused_peers += 1;
                    return;
                }
            },
        };
        let header = frame.header;
        let message = match self.role {
            Role::Vehicle => match self.for_the_vehicle(frame) {
                Some(m) => m,
                None => return,
            },
            Role::GroundStation => match frame.message {
                Ok(m) => InboundMessage::Known(m),
                Err(_) => InboundMessage::Undecoded {
                    msg_id: frame.msg_id,
                },
            },
        };
        self.stats.received += 1;
        out.inbound.push(Inbound {
            peer,
            header,
            message,
            signed: authenticated,
        });
    }

    /// The vehicle's filters on an admitted frame: our own frames echoed back and frames for
    /// other systems or components are dropped; frames the dialect cannot decode are repaired
    /// where they still deserve an answer, else dropped. `None` = dropped (and counted).
    fn for_the_vehicle(&mut self, frame: Frame) -> Option<InboundMessage> {
        if frame.header.system_id == u32::from(self.system_id)
            && frame.header.component_id == self.component_id
        {
            // Our own frames echoed back (a router looping them): never act on them.
            self.stats.dropped_other_target += 1;
            return None;
        }
        let (message, target) = match frame.message {
            Ok(m) => {
                let target = (m.target_system_id(), m.target_component_id());
                (InboundMessage::Known(m), target)
            }
            // A payload of impossible length is not that message at all: never executed,
            // never answered.
            Err(DecodeError::BadLength { .. }) => {
                self.stats.dropped_undecodable += 1;
                return None;
            }
            Err(_) => match repair(frame.msg_id, &frame) {
                Some(repaired) => repaired,
                None => {
                    self.stats.dropped_undecodable += 1;
                    return None;
                }
            },
        };
        if !addressed_to(target.0, target.1, self.system_id, self.component_id) {
            self.stats.dropped_other_target += 1;
            return None;
        }
        Some(message)
    }

    /// Frames refused under signing since the last call (ground station role; bounded by
    /// [`MAX_REFUSED_QUEUE`], beyond which they are only counted).
    pub fn take_refused(&mut self) -> Vec<Refused> {
        std::mem::take(&mut self.refused)
    }

    /// Plan sending `out` to `dest`: one MAVLink 2 frame per allowed destination, each with
    /// that destination's next sequence number.
    pub fn plan_send(&mut self, dest: Destination, out: &Outbound, unix_time_us: u64) -> Planned {
        let mut buf = PlanBuf::default();
        self.plan_send_into(dest, out, unix_time_us, &mut buf);
        Planned {
            datagrams: buf
                .datagrams()
                .map(|d| Datagram {
                    endpoint: d.endpoint,
                    addr: d.addr,
                    bytes: d.bytes.to_vec(),
                })
                .collect(),
            tlog: buf.tlog().map(<[u8]>::to_vec),
        }
    }

    /// [`LinkCore::plan_send`] into `planned`'s reused buffers (cleared first), as the driver
    /// sends: nothing is allocated once they have grown.
    pub fn plan_send_into(
        &mut self,
        dest: Destination,
        out: &Outbound,
        unix_time_us: u64,
        planned: &mut PlanBuf,
    ) {
        planned.clear();
        let signing = self.key.is_some();
        // One id list reused across sends (telemetry goes out every tick).
        let mut ids = std::mem::take(&mut self.send_ids);
        ids.clear();
        let peers = &self.peers;
        let allowed = || peers.allowed(signing).map(|p| p.id);
        match &dest {
            Destination::All => ids.extend(allowed()),
            Destination::AllExcept(except) => {
                ids.extend(allowed().filter(|id| !except.contains(id)))
            }
            Destination::Peer(id) => ids.extend(
                peers
                    .get(*id)
                    .filter(|p| !signing || p.authenticated)
                    .map(|p| p.id),
            ),
        };
        if ids.is_empty() && matches!(dest, Destination::Peer(_)) {
            self.stats.dropped_no_peer += 1;
        }
        self.plan_to(&ids, out, unix_time_us, planned);
        self.send_ids = ids;
    }

    fn plan_to(&mut self, ids: &[PeerId], out: &Outbound, unix_time_us: u64, p: &mut PlanBuf) {
        for &id in ids {
            let (Some(peer), Some(seq)) = (self.peers.get(id).copied(), self.peers.next_seq(id))
            else {
                continue;
            };
            let Some(encoder) = self.encoders.get_mut(peer.endpoint) else {
                continue;
            };
            let start = p.bytes.len();
            match encoder.encode_into(out, seq, unix_time_us, &mut p.bytes) {
                Ok(()) => {
                    let frame = start..p.bytes.len();
                    if self.logging && p.tlog.is_empty() && !never_log(out.message_id()) {
                        append_tlog_record(&mut p.tlog, unix_time_us, &p.bytes[frame.clone()]);
                    }
                    p.sends.push((peer.endpoint, peer.addr, frame));
                }
                Err(e) => {
                    tracing::warn!("not sent: {e}");
                    self.stats.encode_errors += 1;
                    p.clear();
                    return;
                }
            }
        }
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
