//! The core driven by scripted vehicles: fleet, heartbeat, addressing, refusals explained.

use super::*;
use heli_protocol::dialect::*;

fn header(sysid: u8, seq: u8) -> MavHeader {
    MavHeader {
        system_id: u32::from(sysid),
        component_id: 1,
        sequence: seq,
    }
}

fn vehicle_heartbeat(mode: FlightMode, armed: bool) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: mode.custom_mode(),
        mavtype: MavType::MAV_TYPE_HELICOPTER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
        base_mode: heli_protocol::mode::base_mode(armed),
        system_status: MavState::MAV_STATE_STANDBY,
        mavlink_version: 3,
    })
}

/// A ground station that has heard one disarmed STANDBY heartbeat from each of `systems`.
fn hearing(systems: &[u8]) -> Gcs {
    let mut g = Gcs::new(GcsConfig::default(), 0.0);
    for &s in systems {
        g.receive(
            &header(s, 0),
            &vehicle_heartbeat(FlightMode::Standby, false),
            0.0,
        );
    }
    g
}

fn ack(command: MavCmd, result: MavResult, to_sys: u8) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        target_system: to_sys,
        target_component: 190,
        ..Default::default()
    })
}

fn text(s: &str) -> MavMessage {
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity: MavSeverity::MAV_SEVERITY_WARNING,
        text: s.into(),
        ..Default::default()
    })
}

fn finished(events: &[Event]) -> Vec<(TxId, u8, Outcome)> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Finished {
                id, sysid, outcome, ..
            } => Some((*id, *sysid, outcome.clone())),
            _ => None,
        })
        .collect()
}

#[test]
fn heartbeat_at_one_hertz_with_our_identity() {
    let mut g = Gcs::new(GcsConfig::default(), 0.0);
    let mut beats = 0;
    for k in 0..=50 {
        g.tick(f64::from(k) * 0.1);
        beats += g
            .take_outgoing()
            .iter()
            .filter(|m| matches!(m, MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_GCS))
            .count();
    }
    assert_eq!(beats, 6, "t = 0, 1, ..., 5");
    assert_eq!(g.config().system_id, 255);
    assert_eq!(g.config().component_id, 190);
}

#[test]
fn fleet_by_system_id_ignores_ground_stations_and_ourselves() {
    let mut g = hearing(&[1]);
    g.receive(
        &header(2, 0),
        &vehicle_heartbeat(FlightMode::Hold, true),
        0.1,
    );
    let mut gcs = heli_protocol::dialect::HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_GCS,
        ..Default::default()
    };
    gcs.autopilot = MavAutopilot::MAV_AUTOPILOT_INVALID;
    g.receive(&header(254, 0), &MavMessage::HEARTBEAT(gcs), 0.1);
    g.receive(
        &header(255, 0),
        &vehicle_heartbeat(FlightMode::Hold, true),
        0.1,
    );
    // Telemetry before a heartbeat introduces the system is not a vehicle yet.
    g.receive(&header(9, 0), &text("hello"), 0.1);
    assert_eq!(g.vehicles().keys().copied().collect::<Vec<_>>(), vec![1, 2]);
    let events = g.take_events();
    assert_eq!(
        events
            .iter()
            .filter(|e| matches!(e, Event::NewVehicle(_)))
            .count(),
        2
    );
    let v2 = g.vehicle(2).expect("vehicle 2");
    assert_eq!(v2.mode(), Some(FlightMode::Hold));
    assert!(v2.telemetry.armed);
    assert_eq!(v2.connection(1.0, 3.0), Connection::Connected);
    assert!(matches!(v2.connection(5.0, 3.0), Connection::Lost(a) if (a - 4.9).abs() < 1e-9));
}

#[test]
fn packet_loss_from_sequence_numbers() {
    let mut g = hearing(&[1]);
    let att = MavMessage::ATTITUDE(ATTITUDE_DATA::default());
    for seq in [1u8, 2, 4, 5, 8] {
        g.receive(&header(1, seq), &att, 0.1);
    }
    let v = g.vehicle(1).expect("vehicle");
    assert_eq!(v.link.lost_total, 3);
    assert_eq!(v.link.received_total, 6);
}

#[test]
fn frames_refused_by_signing_count_for_a_known_vehicle_and_never_introduce_one() {
    let mut g = Gcs::new(GcsConfig::default(), 0.0);
    g.refused(&header(1, 0), true);
    assert!(
        g.vehicles().is_empty(),
        "a refused frame introduces no vehicle"
    );
    assert_eq!(g.refused_unknown(), 1);
    g.receive(
        &header(1, 0),
        &vehicle_heartbeat(FlightMode::Standby, false),
        0.0,
    );
    g.refused(&header(1, 1), true);
    g.refused(&header(1, 2), false);
    g.refused(&header(1, 3), false);
    let v = g.vehicle(1).expect("vehicle");
    assert_eq!(v.link.refused_unsigned, 1);
    assert_eq!(v.link.refused_bad_signature, 2);
    assert_eq!(v.link.refused(), 3);
    assert_eq!(
        v.link.received_total, 1,
        "refused frames are not received frames"
    );
    assert_eq!(g.refused_unknown(), 1);
}

#[test]
fn command_refusal_carries_the_vehicles_reason() {
    let mut g = hearing(&[1]);
    let id = g.set_mode(1, FlightMode::Track, 0.5);
    let sent = g.take_outgoing();
    match sent.as_slice() {
        [MavMessage::COMMAND_LONG(c)] => {
            assert_eq!(c.command, MavCmd::MAV_CMD_DO_SET_MODE);
            assert_eq!((c.param1, c.param2), (1.0, 2.0));
            assert_eq!((c.target_system, c.target_component), (1, 1));
        }
        other => panic!("{other:?}"),
    }
    // A STATUSTEXT from before the command is not its reason.
    g.receive(&header(1, 1), &text("old news"), 0.4);
    g.receive(&header(1, 2), &text("TRACK refused: arm first"), 0.6);
    // An ACK addressed to another ground station is not ours.
    let other = ack(
        MavCmd::MAV_CMD_DO_SET_MODE,
        MavResult::MAV_RESULT_ACCEPTED,
        200,
    );
    g.receive(&header(1, 3), &other, 0.6);
    assert!(g.pending(id));
    let no = ack(
        MavCmd::MAV_CMD_DO_SET_MODE,
        MavResult::MAV_RESULT_DENIED,
        255,
    );
    g.receive(&header(1, 4), &no, 0.7);
    assert!(!g.pending(id));
    let done = finished(&g.take_events());
    match done.as_slice() {
        [(i, 1, Err(e))] if *i == id => assert_eq!(
            e.to_string(),
            "mode TRACK: refused by vehicle 1: DENIED (vehicle says: TRACK refused: arm first)"
        ),
        other => panic!("{other:?}"),
    }
    assert_eq!(g.log().len(), 2);
}

#[test]
fn acks_from_the_wrong_vehicle_do_not_count_and_silence_times_out() {
    let mut g = hearing(&[1, 2]);
    let id = g.arm(1, true, false, 0.0);
    let yes = ack(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        MavResult::MAV_RESULT_ACCEPTED,
        255,
    );
    g.receive(&header(2, 1), &yes, 0.1);
    assert!(g.pending(id), "vehicle 2 answering does not arm vehicle 1");
    let mut t = 0.0;
    while g.pending(id) && t < 10.0 {
        t += 0.05;
        g.tick(t);
    }
    let commands = g
        .take_outgoing()
        .into_iter()
        .filter(|m| matches!(m, MavMessage::COMMAND_LONG(_)))
        .count();
    assert_eq!(commands, 4);
    match finished(&g.take_events()).as_slice() {
        [(_, 1, Err(TxError::Timeout { attempts: 4, .. }))] => {}
        other => panic!("{other:?}"),
    }
    assert!((t - 3.0).abs() < 0.1, "gave up after 4 × 0.75 s, at {t}");
}

#[test]
fn one_mission_transfer_at_a_time_per_vehicle() {
    let mut g = hearing(&[1, 2]);
    let a = g.mission_download(1, 0.0);
    let b = g.mission_clear(1, 0.0);
    let c = g.mission_clear(2, 0.0);
    assert!(g.pending(a) && !g.pending(b) && g.pending(c));
    match finished(&g.take_events()).as_slice() {
        [(i, 1, Err(TxError::Busy { .. }))] if *i == b => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn params_heard_fill_the_vehicle_table_and_set_confirms() {
    let mut g = hearing(&[1]);
    let id = g.param_set(1, "REF_WN", 4.0, 0.0).expect("name");
    assert!(g.param_set(1, "NAME_LONGER_THAN_16", 1.0, 0.0).is_err());
    let value = MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: 4.0,
        param_count: 50,
        param_index: 1,
        param_id: heli_protocol::param_id::encode_param_id("REF_WN").expect("id"),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    });
    g.receive(&header(1, 1), &value, 0.1);
    assert!(!g.pending(id));
    let v = g.vehicle(1).expect("vehicle");
    assert_eq!(v.params.values["REF_WN"].value, 4.0);
    assert_eq!(v.params.count, Some(50));
}

#[test]
fn chunked_statustext_is_joined() {
    let mut g = hearing(&[1]);
    let chunk = |seq: u8, t: &str| {
        MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity: MavSeverity::MAV_SEVERITY_INFO,
            text: t.into(),
            id: 7,
            chunk_seq: seq,
        })
    };
    let first = "a".repeat(49) + " ";
    g.receive(&header(1, 1), &chunk(0, &first), 0.1);
    g.receive(&header(1, 2), &chunk(1, "tail"), 0.1);
    assert_eq!(g.log().len(), 1);
    assert_eq!(g.log()[0].text, format!("{}tail", first));
}
