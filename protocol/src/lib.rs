//! `heli-protocol`: the MAVLink vocabulary and wire contract of the 3-DOF helicopter, and the
//! one UDP link driver of the vehicle and the ground station.
//!
//! The default build is pure: bytes and values in, bytes and values out, time passed as an
//! argument. Sockets live only behind features: `link` (the UDP link driver both ends use)
//! and `io` (the HIL transports). The vehicle's state machine and the ground station's model
//! use the mode, angle and parameter-id helpers. Both ends take the wire contract from here
//! and define none of their own (message ids are the `mavlink` crate's).
//!
//! - [`ids`]: default system/component ids of the vehicle and of ground stations.
//! - [`mode`]: the flight modes (`custom_mode` numbers and names) and HEARTBEAT `base_mode`.
//! - [`angles`]: elevation/pitch/travel ↔ ATTITUDE roll/pitch/yaw, quaternions, type_mask bits.
//! - [`param_id`]: the 16-byte parameter-name field.
//! - [`setpoint`]: why a SET_ATTITUDE_TARGET is refused, as typed codes (sent as STATUSTEXT).
//! - [`frame`]: sans-IO parsing of one UDP datagram into MAVLink 1/2 frames.
//! - `command`: raw COMMAND_LONG/INT fields and the [`Outbound`] message type (re-exported).
//! - [`encode`]: MAVLink 2 serialization (optionally signed) of an [`Outbound`].
//! - [`enum_repair`]: messages whose only fault is one undefined enum byte, made answerable.
//! - [`hil`]: the HIL wire contract with the plant (simulator process or hardware bridge):
//!   messages, units, encoder counts ↔ angles, a stream deframer for serial lines.
//! - `hil_io` (feature `io`, the only sockets here): blocking UDP and serial HIL transports.
//! - [`endpoint`]: the `udpin:IP:PORT` / `udpout:IP:PORT` link address syntax.
//! - [`signing`]: the signing key, signature verification with replay protection, and the
//!   admission rule for unsigned frames.
//! - [`station`]: what a ground station sends (HEARTBEAT, COMMAND_LONG, a set-point's
//!   SET_ATTITUDE_TARGET), built once for heli-gcs and the vehicle's tests alike.
//! - [`telemetry`]: the vehicle's NAMED_VALUE_FLOAT names and the weights layout of its
//!   DEBUG_FLOAT_ARRAY messages.
//! - [`tlog`]: `.tlog` records with signatures stripped.
//! - [`ftp`]: the MAVLink FTP payload codec (opcodes, NAK codes, header) and its CRC-32.
//! - [`metadata`]: the component-metadata JSON schema (general and parameter files) that
//!   the vehicle serves and ground stations read.
//! - [`link`]: the UDP link of both ends: its pure core (signing admission, peer table with
//!   one sequence counter per destination, addressing, `.tlog` records) in the default
//!   build, and the tokio driver (sockets, wall clock, log file) behind feature `link`.

pub mod angles;
mod command;
pub mod encode;
pub mod endpoint;
pub mod enum_repair;
pub mod frame;
pub mod ftp;
pub mod hil;
#[cfg(feature = "io")]
pub mod hil_io;
pub mod ids;
pub mod link;
pub mod metadata;
pub mod mission_item;
mod mission_raw;
pub mod mode;
pub mod param_id;
pub mod setpoint;
pub mod signing;
pub mod station;
pub mod telemetry;
pub mod tlog;

pub use mavlink;
/// The dialect the helicopter speaks: ArduPilot's, which includes `common` and adds
/// MAV_CMD_NAV_ATTITUDE_TIME (42703) used by missions.
pub use mavlink::dialects::ardupilotmega as dialect;
/// The MAV_FRAME enum, renamed because `mavlink::MavFrame` is the crate's (header, message) pair.
pub use mavlink::dialects::ardupilotmega::MavFrame as MavFrameEnum;
pub use mavlink::dialects::ardupilotmega::MavMessage;
pub use mavlink::{MavHeader, MavlinkVersion};

pub use command::{Outbound, RawCommand, raw_command_id};
pub use encode::{EncodeError, Encoder};
pub use frame::{DecodeError, Frame, FrameError, Signature, parse_datagram};
pub use mission_raw::{RawMissionItem, raw_mission_item};
pub use mode::FlightMode;
pub use signing::{Admission, DropReason, SigningKey, SigningKeyError, Verifier};
pub use tlog::tlog_record;
