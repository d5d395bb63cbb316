//! The ground station's pure core: messages in (`(header, message, now)`), state and
//! outgoing messages out. No sockets, no terminal, no clock reads: the drivers feed it what
//! the link receives and the time, send what [`Gcs::take_outgoing`] returns, and show what
//! [`Gcs::take_events`] reports. Unit tests drive it the same way.
//!
//! - [`Gcs`]: the fleet (vehicles by system id), our heartbeat, the transactions in flight.
//! - [`vehicle`]: one vehicle's connection, link quality, telemetry, parameters.
//! - [`tx`], [`command_tx`], [`param_tx`], [`mission_tx`]: requests with acknowledgement; each
//!   kind is an `Exchange`, and `tx::Retrying` gives every kind the same retries and timeouts.
//! - [`requests`]: one-way messages (setpoints; our heartbeat is `heli_protocol::station`'s).
//! - [`metadata_tx`] and [`param_meta`]: the vehicle's parameter metadata (units, ranges,
//!   descriptions), downloaded from it over MAVLink FTP (component information).

pub(crate) mod command_tx;
pub(crate) mod history;
pub(crate) mod link_quality;
pub(crate) mod metadata_tx;
pub(crate) mod mission_tx;
pub(crate) mod param_meta;
pub(crate) mod param_tx;
pub(crate) mod params;
pub(crate) mod requests;
pub(crate) mod telemetry;
pub(crate) mod tx;
pub(crate) mod vehicle;

#[cfg(test)]
mod tests;

use std::collections::{BTreeMap, VecDeque};

use heli_protocol::dialect::{MISSION_ITEM_INT_DATA, MavCmd, MavSeverity, MavType};
use heli_protocol::mavlink::Message;
use heli_protocol::param_id::ParamIdError;
use heli_protocol::{FlightMode, MavHeader, MavMessage, ids};

use tx::{Outcome, Peer, Retry, Success, Transaction, TxError, TxId};
pub use vehicle::{Connection, Vehicle};

/// The ground station's identity and timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GcsConfig {
    /// Our system id (255 by convention).
    pub system_id: u8,
    /// Our component id (190 = MAV_COMP_ID_MISSIONPLANNER by convention).
    pub component_id: u8,
    /// Seconds between our heartbeats (1 Hz, as vehicles' failsafes expect).
    pub heartbeat_period: f64,
    /// Seconds without a vehicle heartbeat after which its link counts as lost.
    pub lost_after: f64,
    /// Command retry policy.
    pub command_retry: Retry,
    /// Parameter retry policy.
    pub param_retry: Retry,
    /// Mission retry policy.
    pub mission_retry: Retry,
}

impl Default for GcsConfig {
    fn default() -> Self {
        GcsConfig {
            system_id: ids::GCS_SYSTEM_ID,
            component_id: ids::GCS_COMPONENT_ID,
            heartbeat_period: 1.0,
            lost_after: 3.0,
            command_retry: Retry::COMMAND,
            param_retry: Retry::PARAM,
            mission_retry: Retry::MISSION,
        }
    }
}

/// A STATUSTEXT as logged.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    /// GCS time received, s.
    pub t: f64,
    /// Sender system id.
    pub sysid: u8,
    /// Severity.
    pub severity: MavSeverity,
    /// The text (chunks joined).
    pub text: String,
    /// STATUSTEXT `id` of a chunked text (0 for a single one).
    pub chunk_id: u16,
}

/// Lines kept in the STATUSTEXT log.
pub const LOG_LINES: usize = 500;

/// Something the user may want to know about.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A transaction ended.
    Finished {
        /// Which.
        id: TxId,
        /// With which vehicle.
        sysid: u8,
        /// What was asked.
        what: String,
        /// How it ended.
        outcome: Outcome,
    },
    /// A vehicle was heard for the first time.
    NewVehicle(u8),
    /// A STATUSTEXT arrived.
    Text(LogLine),
}

#[derive(Debug)]
struct Active {
    sysid: u8,
    started: f64,
    tx: Box<dyn Transaction>,
}

/// The ground station's state.
#[derive(Debug)]
pub struct Gcs {
    cfg: GcsConfig,
    fleet: BTreeMap<u8, Vehicle>,
    active: BTreeMap<TxId, Active>,
    next_id: u64,
    next_heartbeat: f64,
    log: VecDeque<LogLine>,
    out: Vec<MavMessage>,
    events: Vec<Event>,
    refused_unknown: u64,
}

impl Gcs {
    /// A ground station that sends its first heartbeat at `now`.
    pub fn new(cfg: GcsConfig, now: f64) -> Gcs {
        Gcs {
            cfg,
            fleet: BTreeMap::new(),
            active: BTreeMap::new(),
            next_id: 1,
            next_heartbeat: now,
            log: VecDeque::new(),
            out: Vec::new(),
            events: Vec::new(),
            refused_unknown: 0,
        }
    }

    /// Our configuration.
    pub fn config(&self) -> &GcsConfig {
        &self.cfg
    }

    /// Every vehicle heard, by system id.
    pub fn vehicles(&self) -> &BTreeMap<u8, Vehicle> {
        &self.fleet
    }

    /// One vehicle.
    pub fn vehicle(&self, sysid: u8) -> Option<&Vehicle> {
        self.fleet.get(&sysid)
    }

    /// The STATUSTEXT log, oldest first.
    pub fn log(&self) -> &VecDeque<LogLine> {
        &self.log
    }

    /// Whether transaction `id` is still running.
    pub fn pending(&self, id: TxId) -> bool {
        self.active.contains_key(&id)
    }

    /// Transactions still running, as (vehicle, what).
    pub fn in_flight(&self) -> Vec<(u8, String)> {
        self.active
            .values()
            .map(|a| (a.sysid, a.tx.what()))
            .collect()
    }

    /// Messages to send, in order (each carries its own target ids; send to every peer).
    pub fn take_outgoing(&mut self) -> Vec<MavMessage> {
        std::mem::take(&mut self.out)
    }

    /// Events since the last call, in order.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// A frame claiming to be from `header.system_id` was refused by signing: counted in that
    /// vehicle's link quality if we know it (an unsigned frame never introduces a vehicle),
    /// else in [`Gcs::refused_unknown`].
    pub fn refused(&mut self, header: &MavHeader, unsigned: bool) {
        match u8::try_from(header.system_id)
            .ok()
            .and_then(|s| self.fleet.get_mut(&s))
        {
            Some(v) => v.link.on_refused(unsigned),
            None => self.refused_unknown += 1,
        }
    }

    /// Frames refused by signing from systems we do not know as vehicles.
    pub fn refused_unknown(&self) -> u64 {
        self.refused_unknown
    }

    /// A frame arrived that did not decode (unknown id, bad enum): it still counts for
    /// link quality.
    pub fn receive_undecoded(&mut self, header: &MavHeader, msg_id: u32, now: f64) {
        if let Some(v) = u8::try_from(header.system_id)
            .ok()
            .and_then(|s| self.fleet.get_mut(&s))
        {
            v.link
                .on_frame(header.component_id, header.sequence, msg_id, now);
        }
    }

    /// A message arrived from `header.system_id`/`component_id` at `now`.
    pub fn receive(&mut self, header: &MavHeader, msg: &MavMessage, now: f64) {
        let Ok(sysid) = u8::try_from(header.system_id) else {
            return;
        };
        if sysid == self.cfg.system_id || sysid == ids::BROADCAST {
            return;
        }
        if let MavMessage::HEARTBEAT(h) = msg
            && h.mavtype != MavType::MAV_TYPE_GCS
            && !self.fleet.contains_key(&sysid)
        {
            self.fleet
                .insert(sysid, Vehicle::new(sysid, header.component_id, now));
            self.events.push(Event::NewVehicle(sysid));
        }
        let Some(v) = self.fleet.get_mut(&sysid) else {
            return; // other ground stations, or a vehicle not yet introduced by a heartbeat
        };
        v.receive(header, msg, now);
        if let MavMessage::STATUSTEXT(s) = msg {
            self.statustext(sysid, s, now);
        }
        if !self.addressed_to_us(msg) {
            return;
        }
        let ids: Vec<TxId> = self
            .active
            .iter()
            .filter(|(_, a)| a.sysid == sysid)
            .map(|(id, _)| *id)
            .collect();
        for id in ids {
            let step = match self.active.get_mut(&id) {
                Some(a) => a.tx.on_message(msg, now, &mut self.out),
                None => continue,
            };
            if let Some(outcome) = step {
                self.finish(id, outcome);
            }
        }
    }

    /// Log a STATUSTEXT; a continuation chunk (same `id`, `chunk_seq` > 0) is appended to
    /// the line it continues.
    fn statustext(&mut self, sysid: u8, s: &heli_protocol::dialect::STATUSTEXT_DATA, now: f64) {
        let text = vehicle::statustext(s);
        if s.id != 0 && s.chunk_seq > 0 {
            let open = self
                .log
                .iter_mut()
                .rev()
                .find(|l| l.sysid == sysid && l.chunk_id == s.id);
            if let Some(line) = open {
                line.text.push_str(&text);
                return;
            }
        }
        let line = LogLine {
            t: now,
            sysid,
            severity: s.severity,
            // A chunked text may end its first chunk in the middle of a word gap: keep it.
            text: if s.id == 0 {
                text.trim().to_string()
            } else {
                text
            },
            chunk_id: s.id,
        };
        if self.log.len() == LOG_LINES {
            self.log.pop_front();
        }
        self.log.push_back(line.clone());
        self.events.push(Event::Text(line));
    }

    fn addressed_to_us(&self, msg: &MavMessage) -> bool {
        let sys_ok = msg
            .target_system_id()
            .is_none_or(|s| s == ids::BROADCAST || s == self.cfg.system_id);
        let comp_ok = msg
            .target_component_id()
            .is_none_or(|c| c == ids::BROADCAST || c == self.cfg.component_id);
        sys_ok && comp_ok
    }

    /// Time passes: our heartbeat, retries and timeouts.
    pub fn tick(&mut self, now: f64) {
        if now >= self.next_heartbeat {
            self.out.push(heli_protocol::station::heartbeat());
            // Skip missed beats rather than bursting after a stall.
            self.next_heartbeat = (self.next_heartbeat + self.cfg.heartbeat_period)
                .max(now + self.cfg.heartbeat_period * 0.5);
        }
        for v in self.fleet.values_mut() {
            v.link.expire(now);
        }
        let ids: Vec<TxId> = self.active.keys().copied().collect();
        for id in ids {
            let step = match self.active.get_mut(&id) {
                Some(a) => a.tx.on_tick(now, &mut self.out),
                None => continue,
            };
            if let Some(outcome) = step {
                self.finish(id, outcome);
            }
        }
    }

    /// The latest STATUSTEXT from `sysid` since `since`, to explain a refusal.
    fn reason(&self, sysid: u8, since: f64) -> Option<String> {
        self.log
            .iter()
            .rev()
            .take_while(|l| l.t >= since)
            .find(|l| l.sysid == sysid)
            .map(|l| l.text.clone())
    }

    fn finish(&mut self, id: TxId, outcome: Outcome) {
        let Some(a) = self.active.remove(&id) else {
            return;
        };
        let outcome = outcome.map_err(|e| e.with_reason(self.reason(a.sysid, a.started)));
        if a.tx.exclusive_kind() == Some(metadata_tx::KIND)
            && let Some(v) = self.fleet.get_mut(&a.sysid)
        {
            v.metadata = match &outcome {
                Ok(Success::Metadata(m)) => param_meta::MetaState::loaded(m.clone()),
                Ok(other) => param_meta::MetaState::Unavailable(format!("{other:?}")),
                Err(e) => param_meta::MetaState::Unavailable(e.to_string()),
            };
        }
        self.events.push(Event::Finished {
            id,
            sysid: a.sysid,
            what: a.tx.what(),
            outcome,
        });
    }

    fn peer(&self, sysid: u8) -> Peer {
        Peer {
            system: sysid,
            component: self
                .fleet
                .get(&sysid)
                .map(|v| v.component_id)
                .unwrap_or(ids::VEHICLE_COMPONENT_ID),
        }
    }

    /// Start `tx` with vehicle `sysid`; a second exclusive transfer is refused at once.
    pub fn start(&mut self, sysid: u8, mut tx: Box<dyn Transaction>, now: f64) -> TxId {
        let id = TxId(self.next_id);
        self.next_id += 1;
        if let Some(kind) = tx.exclusive_kind() {
            let clash = self
                .active
                .values()
                .any(|a| a.sysid == sysid && a.tx.exclusive_kind() == Some(kind));
            if clash {
                self.events.push(Event::Finished {
                    id,
                    sysid,
                    what: tx.what(),
                    outcome: Err(TxError::Busy {
                        what: tx.what(),
                        sysid,
                        kind,
                    }),
                });
                return id;
            }
        }
        tx.start(now, &mut self.out);
        self.active.insert(
            id,
            Active {
                sysid,
                started: now,
                tx,
            },
        );
        id
    }

    /// COMMAND_LONG `command` with `params`, described as `what`.
    pub fn command(
        &mut self,
        sysid: u8,
        what: &str,
        command: MavCmd,
        params: [f32; 7],
        now: f64,
    ) -> TxId {
        let tx = command_tx::CommandTx::new(
            self.peer(sysid),
            what.to_string(),
            command,
            params,
            self.cfg.command_retry,
        );
        self.start(sysid, Box::new(tx), now)
    }

    /// Arm (`true`) or disarm; `force` disarms in any mode.
    pub fn arm(&mut self, sysid: u8, arm: bool, force: bool, now: f64) -> TxId {
        let (what, p) = requests::arm_params(arm, force);
        self.command(sysid, what, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p, now)
    }

    /// DO_SET_MODE to `mode`.
    pub fn set_mode(&mut self, sysid: u8, mode: FlightMode, now: f64) -> TxId {
        let what = format!("mode {mode}");
        let p = requests::mode_params(mode);
        self.command(sysid, &what, MavCmd::MAV_CMD_DO_SET_MODE, p, now)
    }

    /// MISSION_START from the first item.
    pub fn mission_start(&mut self, sysid: u8, now: f64) -> TxId {
        self.command(
            sysid,
            "MISSION_START",
            MavCmd::MAV_CMD_MISSION_START,
            [0.0; 7],
            now,
        )
    }

    /// SET_ATTITUDE_TARGET with elevation/travel references (rad). Setpoints have no
    /// acknowledgement in MAVLink: the vehicle's ATTITUDE_TARGET and STATUSTEXT tell.
    pub fn setpoint(&mut self, sysid: u8, elevation: f64, travel: f64, time_boot_ms: u32) {
        let peer = self.peer(sysid);
        self.out
            .push(requests::setpoint(peer, elevation, travel, time_boot_ms));
    }

    /// PARAM_SET `name` = `value`.
    pub fn param_set(
        &mut self,
        sysid: u8,
        name: &str,
        value: f32,
        now: f64,
    ) -> Result<TxId, ParamIdError> {
        let tx = param_tx::ParamSetTx::new(self.peer(sysid), name, value, self.cfg.param_retry)?;
        Ok(self.start(sysid, Box::new(tx), now))
    }

    /// PARAM_REQUEST_READ `name`.
    pub fn param_get(&mut self, sysid: u8, name: &str, now: f64) -> Result<TxId, ParamIdError> {
        let tx = param_tx::ParamGetTx::new(self.peer(sysid), name, self.cfg.param_retry)?;
        Ok(self.start(sysid, Box::new(tx), now))
    }

    /// The whole parameter list.
    pub fn param_list(&mut self, sysid: u8, now: f64) -> TxId {
        let tx = param_tx::ParamListTx::new(self.peer(sysid), self.cfg.param_retry);
        self.start(sysid, Box::new(tx), now)
    }

    /// Download the vehicle's parameter metadata (stored in its [`Vehicle::metadata`]).
    pub fn param_metadata(&mut self, sysid: u8, now: f64) -> TxId {
        let tx = metadata_tx::MetadataTx::new(self.peer(sysid), self.cfg.command_retry);
        if let Some(v) = self.fleet.get_mut(&sysid) {
            v.metadata = param_meta::MetaState::Fetching;
        }
        self.start(sysid, Box::new(tx), now)
    }

    /// Upload a mission.
    pub fn mission_upload(
        &mut self,
        sysid: u8,
        items: Vec<MISSION_ITEM_INT_DATA>,
        now: f64,
    ) -> TxId {
        let tx = mission_tx::MissionUploadTx::new(self.peer(sysid), items, self.cfg.mission_retry);
        self.start(sysid, Box::new(tx), now)
    }

    /// Download the mission.
    pub fn mission_download(&mut self, sysid: u8, now: f64) -> TxId {
        let tx = mission_tx::MissionDownloadTx::new(self.peer(sysid), self.cfg.mission_retry);
        self.start(sysid, Box::new(tx), now)
    }

    /// Clear the mission.
    pub fn mission_clear(&mut self, sysid: u8, now: f64) -> TxId {
        let tx = mission_tx::MissionClearTx::new(self.peer(sysid), self.cfg.mission_retry);
        self.start(sysid, Box::new(tx), now)
    }
}
