//! The vehicle's UDP link layer: several ground stations at once, MAVLink 1 and 2 in, MAVLink 2
//! out, signing, `.tlog` logging.
//!
//! The `mavlink` crate's own UDP connection replies only to the last sender and treats UDP as a
//! byte stream; this layer uses the crate (through `heli-protocol`) for framing and signing only.
//! Split by idea: [`endpoint`] parses link addresses, [`peers`] remembers who to serve,
//! [`core`] is the pure receive/send logic (unit-tested without sockets), [`driver`] is the thin
//! tokio part that owns the sockets, the wall clock and the log file.

pub mod core;
pub mod driver;
pub mod endpoint;
pub mod peers;
mod tlog_file;

use std::path::PathBuf;
use std::time::Duration;

use heli_protocol::{MavHeader, MavMessage, SigningKey, ids};

pub use driver::Link;
pub use endpoint::{Endpoint, EndpointError, default_endpoints};
pub use peers::PeerId;

/// How long a udpin peer may stay silent before it is forgotten (and stops getting telemetry).
pub const DEFAULT_PEER_TIMEOUT: Duration = Duration::from_secs(10);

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
    /// does not define (`param_type`, `mission_type`; see `heli_protocol::enum_repair`),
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
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod driver_tests;
