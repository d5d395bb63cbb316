//! The one UDP link of the vehicle and the ground station: several peers at once, MAVLink 1
//! and 2 in, MAVLink 2 out with one sequence counter per destination, signing, `.tlog` logging.
//!
//! The `mavlink` crate's own UDP connection replies only to the last sender and treats UDP as a
//! byte stream; this layer uses the crate for framing and signing only. Split by idea:
//! [`peers`] remembers who to serve, [`core`] is the pure receive/send logic (unit-tested
//! without sockets, part of the default build), and the driver (feature `link`: the only
//! sockets of this module) is the thin tokio part that owns the sockets, the wall clock
//! ([`unix_time_us`]) and the log file.
//!
//! The two ends differ only where [`Role`] says so:
//!
//! | | [`Role::Vehicle`] | [`Role::GroundStation`] |
//! |---|---|---|
//! | unsigned frames taken under signing | HEARTBEAT, RADIO_STATUS | RADIO_STATUS only (a stranger's heartbeat would show a vehicle that is not real) |
//! | addressing filter (targets, our own frames echoed) | yes | no: a ground station watches everything it hears |
//! | frames the dialect cannot decode | repaired where they still deserve an answer (unknown commands, mission items, enum bytes), else dropped | delivered as [`InboundMessage::Undecoded`] (link-quality figures) |
//! | refused frames kept for [`core::LinkCore::take_refused`] | no (counted only) | yes (bounded) |

pub mod core;
#[cfg(feature = "link")]
mod driver;
#[cfg(feature = "link")]
mod overflow;
pub mod peers;
#[cfg(feature = "link")]
mod tlog_file;

use std::path::PathBuf;
use std::time::Duration;

use crate::endpoint::Endpoint;
use crate::signing::{GCS_UNSIGNED_ALLOWED, UNSIGNED_ALLOWED};
use crate::{MavHeader, MavMessage, SigningKey, ids};

#[cfg(feature = "link")]
pub use driver::{Link, unix_time_us};
pub use peers::PeerId;

/// Which end of the link we are (see the table in the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Role {
    /// The vehicle: acts on what it receives, so filters and repairs it.
    #[default]
    Vehicle,
    /// A ground station: watches and shows what it receives.
    GroundStation,
}

impl Role {
    /// Message ids accepted unsigned under signing.
    pub fn unsigned_allowed(self) -> &'static [u32] {
        match self {
            Role::Vehicle => &UNSIGNED_ALLOWED,
            Role::GroundStation => &GCS_UNSIGNED_ALLOWED,
        }
    }
}

/// How long a udpin peer may stay silent before it is forgotten (and stops getting telemetry).
pub const DEFAULT_PEER_TIMEOUT: Duration = Duration::from_secs(10);

/// Refused frames kept at most between two `take_refused` (beyond that they are only counted).
pub const MAX_REFUSED_QUEUE: usize = 4096;

/// Everything the link needs to start.
#[derive(Debug, Clone)]
pub struct LinkConfig {
    /// Sockets to open, in order (the index is the endpoint number and the signing link id).
    pub endpoints: Vec<Endpoint>,
    /// Our system id (1..=255; 0 is broadcast).
    pub system_id: u8,
    /// Our component id (MAV_COMP_ID_AUTOPILOT1 = 1 by default).
    pub component_id: u8,
    /// Signing key; `None` = accept unsigned, send unsigned.
    pub signing: Option<SigningKey>,
    /// `.tlog` file to write (created or truncated).
    pub tlog: Option<PathBuf>,
    /// Silence after which a udpin peer is forgotten.
    pub peer_timeout: Duration,
    /// Which end we are.
    pub role: Role,
}

impl LinkConfig {
    /// A config for `endpoints` with the vehicle's default ids, no signing, no log.
    pub fn new(endpoints: Vec<Endpoint>) -> LinkConfig {
        LinkConfig {
            endpoints,
            system_id: ids::VEHICLE_SYSTEM_ID,
            component_id: ids::VEHICLE_COMPONENT_ID,
            signing: None,
            tlog: None,
            peer_timeout: DEFAULT_PEER_TIMEOUT,
            role: Role::Vehicle,
        }
    }

    /// A ground station's config for `endpoints`, sending as `system_id`/`component_id`.
    pub fn ground_station(endpoints: Vec<Endpoint>, system_id: u8, component_id: u8) -> LinkConfig {
        LinkConfig {
            system_id,
            component_id,
            role: Role::GroundStation,
            ..LinkConfig::new(endpoints)
        }
    }
}

/// A message for the state machine.
#[derive(Debug, Clone, PartialEq)]
pub struct Inbound {
    /// Who sent it (reply with `Destination::Peer(peer)`).
    pub peer: PeerId,
    /// Sender ids and sequence number.
    pub header: MavHeader,
    /// The message.
    pub message: InboundMessage,
    /// True only if a signing key is set and this frame's signature verified.
    pub signed: bool,
}

impl Inbound {
    /// `message` from `peer`, a ground station at the default ids (255/190), sequence 0,
    /// unsigned: the ground-station traffic of the vehicle's tests, benches and fuzz rig.
    pub fn from_ground_station(peer: PeerId, message: InboundMessage) -> Inbound {
        Inbound {
            peer,
            header: MavHeader {
                system_id: ids::GCS_SYSTEM_ID.into(),
                component_id: ids::GCS_COMPONENT_ID,
                sequence: 0,
            },
            message,
            signed: false,
        }
    }
}

/// What arrived.
// Known carries a whole dialect message; values are consumed at once, boxing would only add
// an allocation per message.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum InboundMessage {
    /// A message the dialect decoded.
    Known(MavMessage),
    /// A COMMAND_LONG/COMMAND_INT the dialect cannot decode (unknown MAV_CMD, or an unknown
    /// MAV_FRAME in COMMAND_INT), addressed to us: answer it with
    /// `Outbound::RawCommandAck { result: MAV_RESULT_UNSUPPORTED, .. }`.
    UnknownCommand {
        /// The MAV_CMD number.
        command: u32,
        /// Addressed system (ours or 0).
        target_system: u8,
        /// Addressed component (ours or 0).
        target_component: u8,
    },
    /// A PARAM_SET or mission-protocol request whose only fault is one enum byte the dialect
    /// does not define (`param_type`, `mission_type`; see `crate::enum_repair`),
    /// addressed to us: it still deserves its PARAM_VALUE or MISSION_ACK.
    InvalidEnum {
        /// The message with a valid stand-in for the bad byte (REAL32, or MISSION).
        message: MavMessage,
        /// The byte received.
        value: u8,
    },
    /// A MISSION_ITEM/MISSION_ITEM_INT the dialect cannot decode (unknown MAV_CMD or
    /// MAV_FRAME), addressed to us: refuse the upload it belongs to with
    /// MAV_MISSION_UNSUPPORTED.
    UndecodableMissionItem {
        /// Item sequence number.
        seq: u16,
        /// The MAV_CMD number.
        command: u16,
        /// MAV_MISSION_TYPE as a number.
        mission_type: u8,
    },
    /// (Ground station only) a valid frame the dialect could not decode.
    Undecoded {
        /// Its message id.
        msg_id: u32,
    },
}

/// Why a received frame was refused under signing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// No signature (MAVLink 1, or MAVLink 2 unsigned).
    Unsigned,
    /// Wrong signature, replayed or stale timestamp.
    BadSignature,
}

/// A frame refused under signing, for link-quality figures (never to act on: the sender's
/// ids are only a claim).
#[derive(Debug, Clone, PartialEq)]
pub struct Refused {
    /// The ids the frame claims.
    pub header: MavHeader,
    /// Message id.
    pub msg_id: u32,
    /// Why.
    pub refusal: Refusal,
}

/// Where to send.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Destination {
    /// Every udpout target and every remembered udpin peer (under signing: only peers that
    /// have sent a correctly signed frame).
    All,
    /// As [`Destination::All`], except these peers (they chose their own interval for this
    /// stream with SET_MESSAGE_INTERVAL).
    AllExcept(Vec<PeerId>),
    /// One peer (nothing is sent if it has been forgotten, or under signing if it is not
    /// authenticated).
    Peer(PeerId),
}

/// Counters of the link's work, for diagnostics and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Datagrams received.
    pub datagrams: u64,
    /// Messages delivered to the state machine.
    pub received: u64,
    /// Runs of bytes that were not a valid frame (junk, truncated frames, bad CRC).
    pub dropped_garbage: u64,
    /// Valid frames the dialect could not decode (unknown id or enum), other than commands.
    pub dropped_undecodable: u64,
    /// Unsigned frames refused under signing.
    pub dropped_unsigned: u64,
    /// Signed frames refused under signing (wrong key, replay, stale timestamp).
    pub dropped_bad_signature: u64,
    /// Frames for another system or component (or our own, echoed back).
    pub dropped_other_target: u64,
    /// Sends to a peer that is forgotten or not allowed.
    pub dropped_no_peer: u64,
    /// Frames from new udpin peers refused because the peer table was full of active ones.
    pub refused_peers: u64,
    /// Datagrams sent.
    pub sent: u64,
    /// Datagrams the socket refused.
    pub send_errors: u64,
    /// Outbound messages that could not be serialized.
    pub encode_errors: u64,
    /// `.tlog` write or flush failures (logging stops at the first write failure).
    pub tlog_errors: u64,
    /// `.tlog` records written.
    pub tlog_records: u64,
    /// Datagrams the kernel dropped because a socket's receive buffer was full (Linux:
    /// SO_RXQ_OVFL; learnt with the next datagram that gets through).
    pub dropped_kernel: u64,
}

#[cfg(test)]
mod tests;

#[cfg(all(test, feature = "link"))]
mod driver_tests;
