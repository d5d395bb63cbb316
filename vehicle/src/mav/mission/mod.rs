//! The mission protocol (upload, download, clear, set current) and the stored mission.
//!
//! Upload: MISSION_COUNT → MISSION_REQUEST_INT(0) ↔ MISSION_ITEM_INT(0) … → MISSION_ACK.
//! Each item is checked as it arrives; the first bad one ends the upload with its
//! MAV_MISSION_RESULT and the old mission stays. A missing item is requested again every
//! [`ITEM_TIMEOUT`] s, at most [`MAX_RETRIES`] times (1.5 s in all), then the upload is
//! cancelled. The uploader's last item resent after the upload completed (our MISSION_ACK
//! was lost) is answered with MISSION_ACK ACCEPTED again. A GCS answering with the legacy MISSION_ITEM is asked with MISSION_REQUEST
//! from then on. Download is driven by the GCS and needs no state here. Only
//! MAV_MISSION_TYPE_MISSION holds items; fence and rally lists are always empty.

// Legacy messages and commands (SET_MODE, MISSION_ITEM, ...) are still sent by ground
// stations in use; answering them is the point, so their deprecation is not a warning here.
#![allow(deprecated)]

pub(crate) mod item;
pub(crate) mod runner;

use crate::link::PeerId;
use heli_protocol::MavMessage;
use heli_protocol::dialect::{
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_DATA,
    MISSION_REQUEST_INT_DATA, MavMissionResult, MavMissionType,
};
use item::{Envelope, Item};

/// Seconds to wait for a requested item before asking again (vehicle clock).
pub const ITEM_TIMEOUT: f64 = 0.25;
/// Requests repeated at most this many times before the upload is cancelled.
pub const MAX_RETRIES: u8 = 5;
/// Most items a mission may have.
pub const MAX_ITEMS: u16 = 512;

/// Who is talking to us: the link peer and the sender's MAVLink ids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sender {
    /// Link peer.
    pub peer: PeerId,
    /// Sender system id.
    pub system: u8,
    /// Sender component id.
    pub component: u8,
}

/// What a mission message changed for the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionChange {
    /// Nothing.
    None,
    /// A new mission replaced the old one.
    Replaced,
    /// The mission was cleared.
    Cleared,
}

#[derive(Debug, Clone, PartialEq)]
struct Upload {
    from: Sender,
    count: u16,
    items: Vec<Item>,
    last_request: f64,
    retries: u8,
    legacy: bool,
}

/// The stored mission and any upload in progress.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Missions {
    items: Vec<Item>,
    id: u32,
    upload: Option<Upload>,
    /// Who completed the stored mission and its item count, until the next COUNT or clear:
    /// their resent last item means our MISSION_ACK was lost, and is answered again.
    finished: Option<(Sender, u16)>,
}

/// Replies to send: (to whom, message).
pub type Replies = Vec<(PeerId, MavMessage)>;

fn ack(
    to: &Sender,
    result: MavMissionResult,
    mission_type: MavMissionType,
    id: u32,
) -> (PeerId, MavMessage) {
    (
        to.peer,
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: to.system,
            target_component: to.component,
            mavtype: result,
            mission_type,
            opaque_id: id,
        }),
    )
}

/// FNV-1a over what the items mean: the mission's `opaque_id` (never 0 for a mission).
/// An uploaded item checked and in the form it is stored in (addressing and the `current`
/// flag cleared), or the MAV_MISSION_RESULT refusing it.
fn stored_form(m: &MISSION_ITEM_INT_DATA, env: &Envelope) -> Result<Item, MavMissionResult> {
    let mut it = item::validate(m, env)?;
    it.wire.target_system = 0;
    it.wire.target_component = 0;
    it.wire.current = 0;
    Ok(it)
}

fn mission_id(items: &[Item]) -> u32 {
    if items.is_empty() {
        return 0;
    }
    let mut h: u32 = 0x811c_9dc5;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= u32::from(*b);
            h = h.wrapping_mul(0x0100_0193);
        }
    };
    for it in items {
        let w = &it.wire;
        eat(&(w.command as u32).to_le_bytes());
        for p in [w.param1, w.param2, w.param3, w.param4, w.z] {
            eat(&p.to_bits().to_le_bytes());
        }
        eat(&w.x.to_le_bytes());
        eat(&w.y.to_le_bytes());
        eat(&[w.frame as u8, w.autocontinue]);
    }
    h.max(1)
}

impl Missions {
    /// The stored items.
    pub fn items(&self) -> &[Item] {
        &self.items
    }

    /// The stored mission's id (0 when empty).
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Whether an upload is in progress (the tests' view of it).
    #[cfg(test)]
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }

    /// MISSION_COUNT: start an upload. `locked` (the mission is being flown) refuses it.
    pub fn count(
        &mut self,
        from: Sender,
        m: &MISSION_COUNT_DATA,
        locked: bool,
        now: f64,
    ) -> (Replies, MissionChange) {
        use MavMissionResult::*;
        let mt = m.mission_type;
        if mt != MavMissionType::MAV_MISSION_TYPE_MISSION {
            // Fence and rally: empty is all we hold.
            let r = if m.count == 0 {
                MAV_MISSION_ACCEPTED
            } else {
                MAV_MISSION_UNSUPPORTED
            };
            return (vec![ack(&from, r, mt, 0)], MissionChange::None);
        }
        if let Some(u) = &self.upload
            && u.from != from
        {
            return (
                vec![ack(&from, MAV_MISSION_DENIED, mt, 0)],
                MissionChange::None,
            );
        }
        if locked {
            return (
                vec![ack(&from, MAV_MISSION_DENIED, mt, 0)],
                MissionChange::None,
            );
        }
        if m.count > MAX_ITEMS {
            self.upload = None;
            return (
                vec![ack(&from, MAV_MISSION_NO_SPACE, mt, 0)],
                MissionChange::None,
            );
        }
        self.finished = None;
        if m.count == 0 {
            self.upload = None;
            self.items.clear();
            self.id = 0;
            return (
                vec![ack(&from, MAV_MISSION_ACCEPTED, mt, 0)],
                MissionChange::Cleared,
            );
        }
        self.upload = Some(Upload {
            from,
            count: m.count,
            items: Vec::new(),
            last_request: now,
            retries: 0,
            legacy: false,
        });
        (self.request_next(), MissionChange::None)
    }

    /// MISSION_ITEM_INT (or a converted legacy MISSION_ITEM, `legacy` = true).
    pub fn item(
        &mut self,
        from: Sender,
        m: &MISSION_ITEM_INT_DATA,
        legacy: bool,
        env: &Envelope,
        now: f64,
    ) -> (Replies, MissionChange) {
        if m.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            // A fence or rally item belongs to no transfer (we never accept those uploads):
            // refuse it for its own type, and keep a MISSION upload in progress going by
            // asking again for the item it needs (issue 10 item 8: it used to stop silently).
            let mut r = vec![ack(
                &from,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                m.mission_type,
                0,
            )];
            if let Some(u) = self.upload.as_mut().filter(|u| u.from == from) {
                u.last_request = now;
                r.extend(self.request_next());
            }
            return (r, MissionChange::None);
        }
        let Some(u) = self.upload.as_mut().filter(|u| u.from == from) else {
            // The uploader resends its last item when our MISSION_ACK was lost: say ACCEPTED
            // again, or it cannot tell a finished upload from a failed one (a 20 % lossy
            // link lost one final ACK in five, tests/test_netem.py). Only the very item we
            // stored last counts; anything else (a stray item, another item with that seq)
            // is ignored, so a stray item is never told it was accepted.
            let last_again = self
                .finished
                .is_some_and(|(f, n)| f == from && u32::from(m.seq) + 1 == u32::from(n))
                && stored_form(m, env).is_ok_and(|it| self.items.last() == Some(&it));
            if last_again {
                let a = ack(
                    &from,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                    m.mission_type,
                    self.id,
                );
                return (vec![a], MissionChange::None);
            }
            return (Vec::new(), MissionChange::None);
        };
        u.legacy |= legacy;
        let expected = u.items.len() as u16;
        if m.seq < expected {
            // A duplicate of an item we have: our next request crossed it. Ignore.
            return (Vec::new(), MissionChange::None);
        }
        if m.seq > expected {
            // An item from the future: ask for the one we need.
            u.last_request = now;
            return (self.request_next(), MissionChange::None);
        }
        match stored_form(m, env) {
            Err(result) => {
                self.upload = None;
                (
                    vec![ack(&from, result, m.mission_type, 0)],
                    MissionChange::None,
                )
            }
            Ok(it) => {
                u.items.push(it);
                u.retries = 0;
                u.last_request = now;
                if u.items.len() == usize::from(u.count) {
                    self.finished = Some((from, u.count));
                    let done = self.upload.take().map(|u| u.items).unwrap_or_default();
                    self.items = done;
                    self.id = mission_id(&self.items);
                    let a = ack(
                        &from,
                        MavMissionResult::MAV_MISSION_ACCEPTED,
                        MavMissionType::MAV_MISSION_TYPE_MISSION,
                        self.id,
                    );
                    (vec![a], MissionChange::Replaced)
                } else {
                    (self.request_next(), MissionChange::None)
                }
            }
        }
    }

    /// An item the dialect could not decode (unknown MAV_CMD or MAV_FRAME) arrived from the
    /// uploader: the upload is refused with MAV_MISSION_UNSUPPORTED and the stored mission
    /// kept. An item from anyone else, or a duplicate of an item already taken, is ignored.
    pub fn undecodable_item(&mut self, from: Sender, seq: u16, mission_type: u8) -> Replies {
        // Only MISSION-type uploads are ever accepted (MISSION_COUNT refuses the others).
        let mission = MavMissionType::MAV_MISSION_TYPE_MISSION;
        let Some(u) = self.upload.as_ref().filter(|u| u.from == from) else {
            return Vec::new();
        };
        if mission_type != mission as u8 || usize::from(seq) < u.items.len() {
            return Vec::new();
        }
        self.upload = None;
        vec![ack(
            &from,
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            mission,
            0,
        )]
    }

    /// Time passes: ask again for a missing item, or give up.
    pub fn tick(&mut self, now: f64) -> Replies {
        let Some(u) = self.upload.as_mut() else {
            return Vec::new();
        };
        if now - u.last_request < ITEM_TIMEOUT - 1e-9 {
            return Vec::new();
        }
        if u.retries >= MAX_RETRIES {
            let from = u.from;
            self.upload = None;
            return vec![ack(
                &from,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                MavMissionType::MAV_MISSION_TYPE_MISSION,
                0,
            )];
        }
        u.retries += 1;
        u.last_request = now;
        self.request_next()
    }

    fn request_next(&self) -> Replies {
        let Some(u) = &self.upload else {
            return Vec::new();
        };
        let seq = u.items.len() as u16;
        let mission_type = MavMissionType::MAV_MISSION_TYPE_MISSION;
        let (target_system, target_component) = (u.from.system, u.from.component);
        let msg = if u.legacy {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system,
                target_component,
                mission_type,
            })
        } else {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system,
                target_component,
                mission_type,
            })
        };
        vec![(u.from.peer, msg)]
    }

    /// MISSION_REQUEST_LIST: the count (download start).
    pub fn request_list(&self, from: Sender, mission_type: MavMissionType) -> Replies {
        let (count, id) = if mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION {
            (self.items.len() as u16, self.id)
        } else {
            (0, 0)
        };
        vec![(
            from.peer,
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: from.system,
                target_component: from.component,
                mission_type,
                opaque_id: id,
            }),
        )]
    }

    /// MISSION_REQUEST_INT / MISSION_REQUEST (`legacy`): one stored item.
    pub fn request_item(
        &self,
        from: Sender,
        seq: u16,
        mission_type: MavMissionType,
        legacy: bool,
    ) -> Replies {
        let found = (mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION)
            .then(|| self.items.get(usize::from(seq)))
            .flatten();
        let Some(it) = found else {
            return vec![ack(
                &from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                mission_type,
                0,
            )];
        };
        let mut w = it.wire.clone();
        w.seq = seq;
        w.target_system = from.system;
        w.target_component = from.component;
        w.mission_type = mission_type;
        let msg = if legacy {
            MavMessage::MISSION_ITEM(item::to_legacy(&w))
        } else {
            MavMessage::MISSION_ITEM_INT(w)
        };
        vec![(from.peer, msg)]
    }

    /// MISSION_CLEAR_ALL. `locked` (being flown) refuses it.
    pub fn clear(
        &mut self,
        from: Sender,
        mission_type: MavMissionType,
        locked: bool,
    ) -> (Replies, MissionChange) {
        use MavMissionType::*;
        let touches_mission = matches!(
            mission_type,
            MAV_MISSION_TYPE_MISSION | MAV_MISSION_TYPE_ALL
        );
        if touches_mission && locked {
            return (
                vec![ack(
                    &from,
                    MavMissionResult::MAV_MISSION_DENIED,
                    mission_type,
                    0,
                )],
                MissionChange::None,
            );
        }
        let change = if touches_mission {
            self.items.clear();
            self.id = 0;
            self.upload = None;
            self.finished = None;
            MissionChange::Cleared
        } else {
            MissionChange::None
        };
        (
            vec![ack(
                &from,
                MavMissionResult::MAV_MISSION_ACCEPTED,
                mission_type,
                0,
            )],
            change,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::item::tests_support::attitude;
    use super::*;

    fn env() -> Envelope {
        Envelope {
            elevation_min: -0.5,
            elevation_max: 0.6,
            travel_max: 100.0,
        }
    }

    const GCS: Sender = Sender {
        peer: 7,
        system: 255,
        component: 190,
    };

    fn count(n: u16) -> MISSION_COUNT_DATA {
        MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }
    }

    fn acks(r: &Replies) -> Vec<MavMissionResult> {
        r.iter()
            .filter_map(|(_, m)| match m {
                MavMessage::MISSION_ACK(a) => Some(a.mavtype),
                _ => None,
            })
            .collect()
    }

    fn requested(r: &Replies) -> Vec<u16> {
        r.iter()
            .filter_map(|(_, m)| match m {
                MavMessage::MISSION_REQUEST_INT(q) => Some(q.seq),
                MavMessage::MISSION_REQUEST(q) => Some(q.seq),
                _ => None,
            })
            .collect()
    }

    fn upload(m: &mut Missions, items: &[MISSION_ITEM_INT_DATA]) -> Replies {
        let (r, _) = m.count(GCS, &count(items.len() as u16), false, 0.0);
        assert_eq!(requested(&r), vec![0]);
        let mut last = Vec::new();
        for it in items {
            last = m.item(GCS, it, false, &env(), 0.0).0;
        }
        last
    }

    #[test]
    fn upload_download_round_trip() {
        let mut m = Missions::default();
        let items = [attitude(0, 2.0, 10.0, 0.0), attitude(1, 3.0, 5.0, 720.0)];
        let r = upload(&mut m, &items);
        assert_eq!(acks(&r), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert_eq!(m.items().len(), 2);
        assert_ne!(m.id(), 0);
        let r = m.request_list(GCS, MavMissionType::MAV_MISSION_TYPE_MISSION);
        assert!(
            matches!(&r[0].1, MavMessage::MISSION_COUNT(c) if c.count == 2 && c.opaque_id == m.id())
        );
        for (i, sent) in items.iter().enumerate() {
            let r = m.request_item(
                GCS,
                i as u16,
                MavMissionType::MAV_MISSION_TYPE_MISSION,
                false,
            );
            match &r[0].1 {
                MavMessage::MISSION_ITEM_INT(w) => {
                    assert_eq!(
                        (w.seq, w.command, w.param1, w.param2, w.param4),
                        (
                            sent.seq,
                            sent.command,
                            sent.param1,
                            sent.param2,
                            sent.param4
                        )
                    );
                    assert_eq!((w.target_system, w.target_component), (255, 190));
                }
                other => panic!("{other:?}"),
            }
            assert!(matches!(
                &m.request_item(
                    GCS,
                    i as u16,
                    MavMissionType::MAV_MISSION_TYPE_MISSION,
                    true
                )[0]
                .1,
                MavMessage::MISSION_ITEM(_)
            ));
        }
        assert_eq!(
            acks(&m.request_item(GCS, 2, MavMissionType::MAV_MISSION_TYPE_MISSION, false)),
            vec![MavMissionResult::MAV_MISSION_INVALID_SEQUENCE]
        );
    }

    #[test]
    fn an_undecodable_item_refuses_the_upload_with_unsupported() {
        let mut m = Missions::default();
        upload(&mut m, &[attitude(0, 2.0, 10.0, 0.0)]);
        let old = m.id();
        m.count(GCS, &count(2), false, 0.0);
        m.item(GCS, &attitude(0, 1.0, 5.0, 0.0), false, &env(), 0.1);
        // A stranger's undecodable item and a duplicate of item 0 change nothing.
        let stranger = Sender { peer: 9, ..GCS };
        assert!(m.undecodable_item(stranger, 1, 0).is_empty());
        assert!(m.undecodable_item(GCS, 0, 0).is_empty());
        assert!(m.uploading());
        let r = m.undecodable_item(GCS, 1, 0);
        assert_eq!(acks(&r), vec![MavMissionResult::MAV_MISSION_UNSUPPORTED]);
        assert!(!m.uploading());
        assert_eq!(m.id(), old, "the stored mission is kept");
    }

    #[test]
    fn a_bad_item_refuses_the_upload_and_keeps_the_old_mission() {
        let mut m = Missions::default();
        upload(&mut m, &[attitude(0, 2.0, 10.0, 0.0)]);
        let old = m.clone();
        let r = upload(
            &mut m,
            &[attitude(0, 2.0, 0.0, 0.0), attitude(1, 2.0, 89.0, 0.0)],
        );
        assert_eq!(acks(&r), vec![MavMissionResult::MAV_MISSION_INVALID_PARAM2]);
        assert_eq!((m.items(), m.id()), (old.items(), old.id()));
        assert!(!m.uploading());
    }

    #[test]
    fn missing_items_are_requested_again_then_the_upload_is_cancelled() {
        let mut m = Missions::default();
        upload(&mut m, &[attitude(0, 2.0, 10.0, 0.0)]);
        let old_items = m.items().to_vec();
        m.count(GCS, &count(3), false, 0.0);
        assert!(m.tick(0.2).is_empty());
        let mut re = 0;
        let mut cancelled = false;
        for k in 1..=20 {
            let r = m.tick(0.25 * k as f64);
            re += requested(&r).len();
            if acks(&r) == vec![MavMissionResult::MAV_MISSION_OPERATION_CANCELLED] {
                cancelled = true;
                assert_eq!(k, 6, "5 retries at 250 ms, cancelled at 1.5 s");
                break;
            }
        }
        assert!(cancelled);
        assert_eq!(re, 5);
        assert!(!m.uploading());
        assert_eq!(m.items(), &old_items[..]);
    }

    #[test]
    fn a_resent_last_item_after_a_lost_ack_is_acknowledged_again() {
        let mut m = Missions::default();
        let items = [attitude(0, 2.0, 10.0, 0.0), attitude(1, 3.0, 5.0, 0.0)];
        assert_eq!(
            acks(&upload(&mut m, &items)),
            vec![MavMissionResult::MAV_MISSION_ACCEPTED]
        );
        let id = m.id();
        // Our ACK was lost: the uploader resends its last item and hears ACCEPTED again, with
        // the same mission id; the mission is unchanged.
        let (r, change) = m.item(GCS, &items[1], false, &env(), 1.0);
        assert_eq!(acks(&r), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert!(matches!(&r[0].1, MavMessage::MISSION_ACK(a) if a.opaque_id == id));
        assert_eq!(change, MissionChange::None);
        assert_eq!(m.items().len(), 2);
        // An earlier item, another item with the last seq (a stray item, not a resend), a
        // stranger's last item, or the last item after a clear: silence.
        assert!(m.item(GCS, &items[0], false, &env(), 1.0).0.is_empty());
        let stray = attitude(1, 1.0, 5.0, 0.0);
        assert!(m.item(GCS, &stray, false, &env(), 1.0).0.is_empty());
        let other = Sender { peer: 8, ..GCS };
        assert!(m.item(other, &items[1], false, &env(), 1.0).0.is_empty());
        m.clear(GCS, MavMissionType::MAV_MISSION_TYPE_MISSION, false);
        assert!(m.item(GCS, &items[1], false, &env(), 1.0).0.is_empty());
    }

    #[test]
    fn out_of_order_duplicates_and_strangers() {
        let mut m = Missions::default();
        m.count(GCS, &count(2), false, 0.0);
        // Item 1 before 0: item 0 is asked for again.
        assert_eq!(
            requested(
                &m.item(GCS, &attitude(1, 1.0, 0.0, 0.0), false, &env(), 0.0)
                    .0
            ),
            vec![0]
        );
        assert_eq!(
            requested(
                &m.item(GCS, &attitude(0, 1.0, 0.0, 0.0), false, &env(), 0.0)
                    .0
            ),
            vec![1]
        );
        // A duplicate of 0 is ignored.
        assert!(
            m.item(GCS, &attitude(0, 1.0, 0.0, 0.0), false, &env(), 0.0)
                .0
                .is_empty()
        );
        // Another GCS cannot start an upload meanwhile, nor inject items.
        let other = Sender {
            peer: 8,
            system: 250,
            component: 190,
        };
        assert_eq!(
            acks(&m.count(other, &count(1), false, 0.0).0),
            vec![MavMissionResult::MAV_MISSION_DENIED]
        );
        assert!(
            m.item(other, &attitude(1, 1.0, 0.0, 0.0), false, &env(), 0.0)
                .0
                .is_empty()
        );
        // A legacy item switches our requests to MISSION_REQUEST; the upload completes.
        let (r, change) = m.item(GCS, &attitude(1, 1.0, 0.0, 0.0), true, &env(), 0.0);
        assert_eq!(acks(&r), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert_eq!(change, MissionChange::Replaced);
    }

    #[test]
    fn a_fence_item_in_a_mission_upload_does_not_stop_the_transfer() {
        let mut m = Missions::default();
        m.count(GCS, &count(2), false, 0.0);
        m.item(GCS, &attitude(0, 1.0, 5.0, 0.0), false, &env(), 0.1);
        let fence = MISSION_ITEM_INT_DATA {
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
            ..attitude(1, 1.0, 5.0, 0.0)
        };
        let (r, _) = m.item(GCS, &fence, false, &env(), 0.2);
        assert_eq!(acks(&r), vec![MavMissionResult::MAV_MISSION_UNSUPPORTED]);
        assert!(matches!(&r[0].1, MavMessage::MISSION_ACK(a)
            if a.mission_type == MavMissionType::MAV_MISSION_TYPE_FENCE));
        assert_eq!(
            requested(&r),
            vec![1],
            "the MISSION item is asked for again"
        );
        assert!(m.uploading());
        let (r, change) = m.item(GCS, &attitude(1, 1.0, 5.0, 0.0), false, &env(), 0.3);
        assert_eq!(acks(&r), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert_eq!(change, MissionChange::Replaced);
    }

    #[test]
    fn locked_count_clear_and_other_types() {
        let mut m = Missions::default();
        upload(&mut m, &[attitude(0, 2.0, 10.0, 0.0)]);
        assert_eq!(
            acks(&m.count(GCS, &count(1), true, 0.0).0),
            vec![MavMissionResult::MAV_MISSION_DENIED]
        );
        let mt = MavMissionType::MAV_MISSION_TYPE_MISSION;
        assert_eq!(
            acks(&m.clear(GCS, mt, true).0),
            vec![MavMissionResult::MAV_MISSION_DENIED]
        );
        assert_eq!(m.items().len(), 1);
        let fence = MavMissionType::MAV_MISSION_TYPE_FENCE;
        let c = MISSION_COUNT_DATA {
            mission_type: fence,
            ..count(3)
        };
        assert_eq!(
            acks(&m.count(GCS, &c, false, 0.0).0),
            vec![MavMissionResult::MAV_MISSION_UNSUPPORTED]
        );
        assert!(
            matches!(&m.request_list(GCS, fence)[0].1, MavMessage::MISSION_COUNT(c) if c.count == 0)
        );
        let (r, change) = m.clear(GCS, mt, false);
        assert_eq!(
            (acks(&r), change),
            (
                vec![MavMissionResult::MAV_MISSION_ACCEPTED],
                MissionChange::Cleared
            )
        );
        assert!(m.items().is_empty());
        assert_eq!(
            acks(&m.count(GCS, &count(1000), false, 0.0).0),
            vec![MavMissionResult::MAV_MISSION_NO_SPACE]
        );
    }
}
