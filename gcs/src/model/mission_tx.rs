//! The mission protocol from the ground station's side (MAVLink mission microservice).
//!
//! Upload: MISSION_COUNT → the vehicle asks MISSION_REQUEST_INT(seq) (or the legacy
//! MISSION_REQUEST, answered with the legacy float MISSION_ITEM) → MISSION_ITEM_INT(seq) … →
//! MISSION_ACK with the vehicle's verdict. The vehicle drives the item exchange and re-asks
//! for lost items itself; we resend MISSION_COUNT while nothing has been asked.
//! Download: MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT(seq) ↔
//! MISSION_ITEM_INT(seq) … → our MISSION_ACK(ACCEPTED); a lost answer is asked for again.
//! Clear: MISSION_CLEAR_ALL → MISSION_ACK. Only MAV_MISSION_TYPE_MISSION is used.

// The legacy MISSION_REQUEST/MISSION_ITEM pair is still spoken by ground stations and
// vehicles in use; answering it is the point.
#![allow(deprecated)]

use heli_protocol::MavMessage;
use heli_protocol::dialect::{
    MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
    MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA, MavMissionResult, MavMissionType,
};

use super::tx::{Exchange, Out, Peer, Retrier, Retry, Retrying, Step, Success, TxError};

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
const KIND: &str = "mission transfer";

/// A MAV_MISSION_RESULT without its prefix ("INVALID_PARAM2").
pub fn mission_result_name(r: MavMissionResult) -> String {
    let s = format!("{r:?}");
    s.strip_prefix("MAV_MISSION_").unwrap_or(&s).to_string()
}

pub use heli_protocol::mission_item::{from_legacy, to_legacy};

fn refused(what: &str, peer: Peer, result: MavMissionResult) -> TxError {
    TxError::Refused {
        what: what.to_string(),
        sysid: peer.system,
        result: mission_result_name(result),
        reason: None,
    }
}

/// Uploading a mission.
#[derive(Debug)]
pub struct MissionUploadTx {
    peer: Peer,
    items: Vec<MISSION_ITEM_INT_DATA>,
    asked: bool,
}

impl MissionUploadTx {
    /// Upload `items` (their seq and target fields are set here) to `peer`.
    pub fn new(peer: Peer, items: Vec<MISSION_ITEM_INT_DATA>, retry: Retry) -> Retrying<Self> {
        let items = items
            .into_iter()
            .enumerate()
            .map(|(i, mut it)| {
                it.seq = i as u16;
                it.target_system = peer.system;
                it.target_component = peer.component;
                it.mission_type = MISSION;
                it
            })
            .collect();
        let tx = MissionUploadTx {
            peer,
            items,
            asked: false,
        };
        Retrying::new(tx, retry)
    }

    fn count(&self) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.items.len() as u16,
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MISSION,
            opaque_id: 0,
        })
    }

    fn answer(
        &mut self,
        seq: u16,
        legacy: bool,
        now: f64,
        rt: &mut Retrier,
        out: &mut Vec<MavMessage>,
    ) -> Step {
        let Some(item) = self.items.get(usize::from(seq)) else {
            return Some(Err(TxError::Refused {
                what: self.what(),
                sysid: self.peer.system,
                result: format!("vehicle asked for item {seq} of {}", self.items.len()),
                reason: None,
            }));
        };
        out.push(if legacy {
            MavMessage::MISSION_ITEM(to_legacy(item))
        } else {
            MavMessage::MISSION_ITEM_INT(item.clone())
        });
        self.asked = true;
        rt.progress(now);
        None
    }
}

impl Exchange for MissionUploadTx {
    fn what(&self) -> String {
        format!("mission upload ({} items)", self.items.len())
    }

    fn exclusive_kind(&self) -> Option<&'static str> {
        Some(KIND)
    }

    fn sysid(&self) -> u8 {
        self.peer.system
    }

    fn first(&mut self, out: &mut Out) {
        out.push(self.count());
    }

    fn on_message(&mut self, msg: &MavMessage, now: f64, rt: &mut Retrier, out: &mut Out) -> Step {
        match msg {
            MavMessage::MISSION_REQUEST_INT(r) if r.mission_type == MISSION => {
                self.answer(r.seq, false, now, rt, out)
            }
            MavMessage::MISSION_REQUEST(r) if r.mission_type == MISSION => {
                self.answer(r.seq, true, now, rt, out)
            }
            MavMessage::MISSION_ACK(a) if a.mission_type == MISSION => match a.mavtype {
                MavMissionResult::MAV_MISSION_ACCEPTED => Some(Ok(Success::Done)),
                other => Some(Err(refused(&self.what(), self.peer, other))),
            },
            _ => None,
        }
    }

    fn resend(&mut self, _send: u32, out: &mut Out) {
        // Before the first request our COUNT may have been lost; after it, the
        // vehicle re-asks for anything it misses.
        if !self.asked {
            out.push(self.count());
        }
    }
}

/// Downloading the mission.
#[derive(Debug)]
pub struct MissionDownloadTx {
    peer: Peer,
    count: Option<u16>,
    items: Vec<MISSION_ITEM_INT_DATA>,
}

impl MissionDownloadTx {
    /// Download the mission of `peer`.
    pub fn new(peer: Peer, retry: Retry) -> Retrying<Self> {
        let tx = MissionDownloadTx {
            peer,
            count: None,
            items: Vec::new(),
        };
        Retrying::new(tx, retry)
    }

    fn list(&self) -> MavMessage {
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MISSION,
        })
    }

    fn request(&self, seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MISSION,
        })
    }

    fn ack(&self) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: self.peer.system,
            target_component: self.peer.component,
            mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
            mission_type: MISSION,
            opaque_id: 0,
        })
    }

    fn next_or_done(&mut self, now: f64, rt: &mut Retrier, out: &mut Vec<MavMessage>) -> Step {
        rt.progress(now);
        let n = self.count?;
        let next = self.items.len() as u16;
        if next >= n {
            out.push(self.ack());
            return Some(Ok(Success::Mission(std::mem::take(&mut self.items))));
        }
        out.push(self.request(next));
        None
    }

    fn item(
        &mut self,
        item: MISSION_ITEM_INT_DATA,
        now: f64,
        rt: &mut Retrier,
        out: &mut Vec<MavMessage>,
    ) -> Step {
        // Only the item asked for counts; duplicates of earlier ones are answers to retries.
        if self.count.is_none() || item.seq != self.items.len() as u16 {
            return None;
        }
        self.items.push(item);
        self.next_or_done(now, rt, out)
    }
}

impl Exchange for MissionDownloadTx {
    fn what(&self) -> String {
        "mission download".into()
    }

    fn exclusive_kind(&self) -> Option<&'static str> {
        Some(KIND)
    }

    fn sysid(&self) -> u8 {
        self.peer.system
    }

    fn first(&mut self, out: &mut Out) {
        out.push(self.list());
    }

    fn on_message(&mut self, msg: &MavMessage, now: f64, rt: &mut Retrier, out: &mut Out) -> Step {
        match msg {
            MavMessage::MISSION_COUNT(c) if c.mission_type == MISSION && self.count.is_none() => {
                self.count = Some(c.count);
                self.next_or_done(now, rt, out)
            }
            MavMessage::MISSION_ITEM_INT(i) if i.mission_type == MISSION => {
                self.item(i.clone(), now, rt, out)
            }
            MavMessage::MISSION_ITEM(i) if i.mission_type == MISSION => {
                self.item(from_legacy(i), now, rt, out)
            }
            MavMessage::MISSION_ACK(a)
                if a.mission_type == MISSION
                    && a.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED =>
            {
                Some(Err(refused(&self.what(), self.peer, a.mavtype)))
            }
            _ => None,
        }
    }

    fn resend(&mut self, _send: u32, out: &mut Out) {
        let again = match self.count {
            None => self.list(),
            Some(_) => self.request(self.items.len() as u16),
        };
        out.push(again);
    }
}

/// Clearing the mission.
#[derive(Debug)]
pub struct MissionClearTx {
    peer: Peer,
}

impl MissionClearTx {
    /// Clear the mission of `peer`.
    pub fn new(peer: Peer, retry: Retry) -> Retrying<Self> {
        Retrying::new(MissionClearTx { peer }, retry)
    }

    fn message(&self) -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: self.peer.system,
            target_component: self.peer.component,
            mission_type: MISSION,
        })
    }
}

impl Exchange for MissionClearTx {
    fn what(&self) -> String {
        "mission clear".into()
    }

    fn exclusive_kind(&self) -> Option<&'static str> {
        Some(KIND)
    }

    fn sysid(&self) -> u8 {
        self.peer.system
    }

    fn first(&mut self, out: &mut Out) {
        out.push(self.message());
    }

    fn on_message(&mut self, msg: &MavMessage, _: f64, _: &mut Retrier, _: &mut Out) -> Step {
        match msg {
            MavMessage::MISSION_ACK(a) if a.mission_type == MISSION => match a.mavtype {
                MavMissionResult::MAV_MISSION_ACCEPTED => Some(Ok(Success::Done)),
                other => Some(Err(refused(&self.what(), self.peer, other))),
            },
            _ => None,
        }
    }
}

#[cfg(test)]
#[path = "mission_tx_tests.rs"]
mod tests;
