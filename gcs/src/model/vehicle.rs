//! One vehicle as the ground station knows it: who it is, whether its link is alive and how
//! good it is, its telemetry and its parameters.

use heli_protocol::dialect::{MavMessage, STATUSTEXT_DATA};
use heli_protocol::mavlink::Message;
use heli_protocol::{FlightMode, MavHeader};

use super::link_quality::LinkQuality;
use super::params::ParamTable;
use super::telemetry::Telemetry;

/// Whether a vehicle's heartbeat is current.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Connection {
    /// Heartbeat within the last `lost_after` seconds.
    Connected,
    /// No heartbeat for this many seconds.
    Lost(f64),
}

/// One vehicle of the fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    /// MAVLink system id.
    pub system_id: u8,
    /// Component id of its autopilot (the one that sent its first heartbeat).
    pub component_id: u8,
    /// GCS time first heard, s.
    pub first_seen: f64,
    /// Link quality.
    pub link: LinkQuality,
    /// Flight state and histories.
    pub telemetry: Telemetry,
    /// Parameters heard.
    pub params: ParamTable,
    /// Parameter metadata downloaded from it.
    pub metadata: super::param_meta::MetaState,
}

/// A STATUSTEXT's text up to its first NUL (a chunk of a long text keeps its spaces);
/// invalid UTF-8 is replaced, not dropped.
pub fn statustext(s: &STATUSTEXT_DATA) -> String {
    let end = s.text.iter().position(|&b| b == 0).unwrap_or(s.text.len());
    String::from_utf8_lossy(&s.text[..end]).into_owned()
}

impl Vehicle {
    /// A vehicle first heard at `now` from component `component_id`.
    pub fn new(system_id: u8, component_id: u8, now: f64) -> Vehicle {
        Vehicle {
            system_id,
            component_id,
            first_seen: now,
            link: LinkQuality::default(),
            telemetry: Telemetry::default(),
            params: ParamTable::default(),
            metadata: Default::default(),
        }
    }

    /// A message from this vehicle (any of its components) at `now`.
    pub fn receive(&mut self, header: &MavHeader, msg: &MavMessage, now: f64) {
        self.link
            .on_frame(header.component_id, header.sequence, msg.message_id(), now);
        // Telemetry and identity come from the autopilot component only: a camera or
        // companion computer of the same system has its own heartbeat and mode.
        if header.component_id != self.component_id {
            return;
        }
        if let MavMessage::HEARTBEAT(_) = msg {
            self.link.on_heartbeat(now);
        }
        if let MavMessage::PARAM_VALUE(p) = msg {
            self.params.on_value(p);
        }
        self.telemetry.update(msg, now);
    }

    /// Connected or lost at `now`, given the loss threshold.
    pub fn connection(&self, now: f64, lost_after: f64) -> Connection {
        match self.link.heartbeat_age(now) {
            Some(age) if age < lost_after => Connection::Connected,
            Some(age) => Connection::Lost(age),
            None => Connection::Lost(now - self.first_seen),
        }
    }

    /// The flight mode's name, or the raw number for a mode we do not know.
    pub fn mode_name(&self) -> String {
        match self.telemetry.mode {
            Some(m) => m.name().to_string(),
            None => format!("mode {}", self.telemetry.custom_mode),
        }
    }

    /// The flight mode, if known.
    pub fn mode(&self) -> Option<FlightMode> {
        self.telemetry.mode
    }
}
