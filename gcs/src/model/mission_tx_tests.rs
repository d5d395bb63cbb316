//! Tests of the mission transfers against a scripted vehicle.

#![allow(deprecated)]

use super::*;
use crate::model::tx::Transaction;
use heli_protocol::MavFrameEnum;
use heli_protocol::dialect::{MISSION_REQUEST_DATA, MavCmd};

const PEER: Peer = Peer::VEHICLE;
const RETRY: Retry = Retry {
    interval: 1.5,
    attempts: 3,
};

fn item(time: f32, elev: f32, travel: f32) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_ATTITUDE_TIME,
        frame: MavFrameEnum::MAV_FRAME_MISSION,
        param1: time,
        param2: elev,
        param4: travel,
        autocontinue: 1,
        ..Default::default()
    }
}

fn req_int(seq: u16) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: 255,
        target_component: 190,
        mission_type: MISSION,
    })
}

fn ack(result: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 255,
        target_component: 190,
        mavtype: result,
        mission_type: MISSION,
        opaque_id: 0,
    })
}

#[test]
fn upload_answers_int_and_legacy_requests() {
    let mut out = Vec::new();
    let mut t = MissionUploadTx::new(
        PEER,
        vec![item(5.0, 10.0, 0.0), item(5.0, 0.0, 720.0)],
        RETRY,
    );
    t.start(0.0, &mut out);
    assert!(matches!(&out[0], MavMessage::MISSION_COUNT(c) if c.count == 2));
    out.clear();
    assert_eq!(t.on_message(&req_int(0), 0.1, &mut out), None);
    match out.as_slice() {
        [MavMessage::MISSION_ITEM_INT(i)] => {
            assert_eq!((i.seq, i.target_system, i.param2), (0, 1, 10.0));
        }
        other => panic!("{other:?}"),
    }
    out.clear();
    let legacy = MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
        seq: 1,
        target_system: 255,
        target_component: 190,
        mission_type: MISSION,
    });
    assert_eq!(t.on_message(&legacy, 0.2, &mut out), None);
    match out.as_slice() {
        [MavMessage::MISSION_ITEM(i)] => assert_eq!((i.seq, i.param4), (1, 720.0)),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        t.on_message(&ack(MavMissionResult::MAV_MISSION_ACCEPTED), 0.3, &mut out),
        Some(Ok(Success::Done))
    );
}

#[test]
fn upload_refusal_names_the_result_and_lost_count_is_resent() {
    let mut out = Vec::new();
    let mut t = MissionUploadTx::new(PEER, vec![item(5.0, 80.0, 0.0)], RETRY);
    t.start(0.0, &mut out);
    assert_eq!(t.on_tick(1.5, &mut out), None);
    assert_eq!(out.len(), 2, "COUNT sent again");
    assert!(matches!(out[1], MavMessage::MISSION_COUNT(_)));
    let _ = t.on_message(&req_int(0), 1.6, &mut out);
    match t.on_message(
        &ack(MavMissionResult::MAV_MISSION_INVALID_PARAM2),
        1.7,
        &mut out,
    ) {
        Some(Err(e)) => assert!(e.to_string().contains("INVALID_PARAM2"), "{e}"),
        other => panic!("{other:?}"),
    }
    // Asking beyond the count is a protocol error, reported.
    let mut t = MissionUploadTx::new(PEER, vec![item(5.0, 0.0, 0.0)], RETRY);
    t.start(0.0, &mut out);
    assert!(matches!(
        t.on_message(&req_int(4), 0.1, &mut out),
        Some(Err(TxError::Refused { .. }))
    ));
}

#[test]
fn upload_times_out_when_nobody_answers() {
    let mut out = Vec::new();
    let mut t = MissionUploadTx::new(PEER, vec![item(5.0, 0.0, 0.0)], RETRY);
    t.start(0.0, &mut out);
    let mut end = None;
    for k in 1..10 {
        if let Some(r) = t.on_tick(f64::from(k) * 1.5, &mut out) {
            end = Some(r);
            break;
        }
    }
    assert!(matches!(
        end,
        Some(Err(TxError::Timeout { attempts: 3, .. }))
    ));
    assert_eq!(out.len(), 3);
}

#[test]
fn download_requests_each_item_then_acks() {
    let mut out = Vec::new();
    let mut t = MissionDownloadTx::new(PEER, RETRY);
    t.start(0.0, &mut out);
    assert!(matches!(out[0], MavMessage::MISSION_REQUEST_LIST(_)));
    out.clear();
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 2,
        mission_type: MISSION,
        ..Default::default()
    });
    assert_eq!(t.on_message(&count, 0.1, &mut out), None);
    assert!(matches!(&out[0], MavMessage::MISSION_REQUEST_INT(r) if r.seq == 0));
    let mut i0 = item(5.0, 10.0, 0.0);
    i0.mission_type = MISSION;
    assert_eq!(
        t.on_message(&MavMessage::MISSION_ITEM_INT(i0.clone()), 0.2, &mut out),
        None
    );
    assert!(matches!(&out[1], MavMessage::MISSION_REQUEST_INT(r) if r.seq == 1));
    // The answer to item 1 is lost: asked again after the timeout.
    assert_eq!(t.on_tick(1.8, &mut out), None);
    assert!(matches!(&out[2], MavMessage::MISSION_REQUEST_INT(r) if r.seq == 1));
    // A vehicle answering with the legacy item is understood too.
    let mut i1 = to_legacy(&item(3.0, 0.0, -90.0));
    i1.seq = 1;
    i1.mission_type = MISSION;
    match t.on_message(&MavMessage::MISSION_ITEM(i1), 1.9, &mut out) {
        Some(Ok(Success::Mission(items))) => {
            assert_eq!(items.len(), 2);
            assert_eq!(items[1].param4, -90.0);
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        out.last(),
        Some(MavMessage::MISSION_ACK(a)) if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED
    ));
}

#[test]
fn empty_download_and_clear() {
    let mut out = Vec::new();
    let mut t = MissionDownloadTx::new(PEER, RETRY);
    t.start(0.0, &mut out);
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 0,
        mission_type: MISSION,
        ..Default::default()
    });
    assert_eq!(
        t.on_message(&count, 0.1, &mut out),
        Some(Ok(Success::Mission(vec![])))
    );
    let mut c = MissionClearTx::new(PEER, RETRY);
    c.start(0.0, &mut out);
    assert!(matches!(out.last(), Some(MavMessage::MISSION_CLEAR_ALL(_))));
    assert_eq!(
        c.on_message(&ack(MavMissionResult::MAV_MISSION_ACCEPTED), 0.1, &mut out),
        Some(Ok(Success::Done))
    );
}
