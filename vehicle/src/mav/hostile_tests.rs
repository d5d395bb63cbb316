//! Regression tests for the hostile-input cases of issue 10, each named after the problem it
//! pins, driven like the rest of the state machine's tests (messages in, hand-advanced clock).

#![allow(deprecated)]

use super::*;

fn ack_of(out: &[(Destination, Outbound)], command: MavCmd) -> Option<MavResult> {
    msgs(out).into_iter().find_map(|m| match m {
        MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
        _ => None,
    })
}

fn force_disarm(h: &mut H) {
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
}

// ---------------------------------------------------------------- item 1: arming at rest

#[test]
fn arm_refused_while_falling() {
    // The rig: no rate sensors, and the disarmed pilot resets its rate estimate every tick,
    // so the rates the state machine sees during a fall are zero. Only the angles move.
    let mut h = H::new();
    let stop = (-27.5f64).to_radians();
    h.v.set_rest_elevation(Some(stop));
    h.snap.angles = [stop, 0.0, 0.0];
    h.arm();
    h.snap.angles = [12f64.to_radians(), 0.0, 0.0];
    h.run(2.0, false);
    force_disarm(&mut h);
    // Falls 12° → −27.5° in 0.75 s; ARM 0.15 s after the disarm.
    let fall = |t: f64| {
        let e = 12f64.to_radians() + (stop - 12f64.to_radians()) * (t / 0.75).min(1.0).powi(2);
        [e, 0.0, 0.0]
    };
    let t0 = h.now;
    while h.now - t0 < 0.15 {
        h.snap.angles = fall(h.now - t0);
        h.snap.rates = [0.0; 3];
        h.tick();
    }
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0), 0),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        "ARM accepted while falling"
    );
    // Lands on its stop at 0.75 s; resting 0.5 s later it may arm.
    while h.now - t0 < 0.75 + flight::REST_DWELL - 0.05 {
        h.snap.angles = fall(h.now - t0);
        h.tick();
    }
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0), 0),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        "not yet at rest for the dwell"
    );
    h.run(0.2, false);
    h.arm();
}

#[test]
fn arm_refused_off_its_stop_and_right_after_a_disarm() {
    let mut h = H::new();
    let stop = (-27.5f64).to_radians();
    h.v.set_rest_elevation(Some(stop));
    // Held still 10° above the stop (a hand under the rig): not resting on its stop.
    h.snap.angles = [stop + 0.17, 0.0, 0.0];
    h.run(1.0, false);
    let out = h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0);
    assert_eq!(
        ack_of(&out, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        Some(MavResult::MAV_RESULT_TEMPORARILY_REJECTED)
    );
    assert!(texts(&out).iter().any(|t| t.contains("stop")), "{out:?}");
    h.snap.angles = [stop, 0.0, 0.0];
    h.arm();
    force_disarm(&mut h);
    // No tick has seen the plant since the disarm: the rest must be established again.
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0), 0),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    // A NaN angle is not rest either.
    h.snap.angles = [f64::NAN, 0.0, 0.0];
    h.run(1.0, false);
    assert!(h.v.flight.rest.is_none());
}

// ---------------------------------------------------------------- item 2: signed heartbeats

#[test]
fn unsigned_heartbeats_do_not_hold_off_the_failsafe() {
    let mut h = H::new();
    h.v.set_signing_required(true);
    h.arm();
    assert_eq!(h.mode(FlightMode::Track), MavResult::MAV_RESULT_ACCEPTED);
    // A stranger's unsigned GCS heartbeats, 10 per second, for 7 s.
    for _ in 0..70 {
        h.peer_says(9, 200, gcs_heartbeat(), false);
        for _ in 0..10 {
            h.tick();
        }
    }
    assert_eq!(h.v.mode(), FlightMode::Hold, "the failsafe fired at 5 s");
    // Signed heartbeats do count.
    h.mode(FlightMode::Track);
    for _ in 0..70 {
        h.peer_says(GCS_PEER, 255, gcs_heartbeat(), true);
        for _ in 0..10 {
            h.tick();
        }
    }
    assert_eq!(h.v.mode(), FlightMode::Track);
}

// ---------------------------------------------------------------- item 4: STATUSTEXT floods

#[test]
fn statustext_rate_limit_not_bypassed_by_varying_the_value() {
    let mut h = H::tracking();
    h.run(1.0, true);
    let mut texts_to_others = 0;
    let mut texts_total = 0;
    for i in 0..200 {
        let out = h.send(MavMessage::SET_ATTITUDE_TARGET(setpoint(
            80.0 + f64::from(i) * 0.05,
            0.0,
        )));
        texts_total += texts(&out).len();
        texts_to_others += out
            .iter()
            .filter(|(d, o)| *d != Destination::Peer(GCS_PEER) && o.message_id() == 253)
            .count();
        if i % 2 == 0 {
            h.tick();
        }
    }
    assert!(
        texts_total <= 2,
        "{texts_total} STATUSTEXT for 200 refusals in 1 s"
    );
    assert_eq!(texts_to_others, 0, "a refusal is told to its sender only");
}

// ---------------------------------------------------------------- item 5: intervals

#[test]
fn heartbeat_cannot_be_silenced() {
    let mut h = H::new();
    for p2 in [-1.0, 5e6, 1000.0] {
        assert_eq!(
            h.cmd(
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [0.0, p2, 0.0, 0.0, 0.0, 0.0, 0.0],
                0
            ),
            MavResult::MAV_RESULT_DENIED,
            "HEARTBEAT interval {p2}"
        );
    }
    assert_eq!(count_id(&h.run(3.0, false), 0), 3);
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, [0.0; 7], 0),
        MavResult::MAV_RESULT_ACCEPTED,
        "back to default is fine"
    );
}

// ---------------------------------------------------------------- item 6: AVAILABLE_MODES

#[test]
fn available_modes_index_nan_or_negative_is_denied() {
    let mut h = H::new();
    for index in [f32::NAN, -1.0, 1.5, 6.0, f32::INFINITY] {
        let out = h.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 435.0, index);
        assert_eq!(
            ack_of(&out, MavCmd::MAV_CMD_REQUEST_MESSAGE),
            Some(MavResult::MAV_RESULT_DENIED),
            "index {index}"
        );
        assert_eq!(count_id(&out, 435), 0);
    }
    for (index, n) in [(0.0, 5), (1.0, 1), (5.0, 1)] {
        let out = h.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 435.0, index);
        assert_eq!(count_id(&out, 435), n, "index {index}");
    }
}

// ---------------------------------------------------------------- MAVSDK's DO_SET_MODE

#[test]
fn do_set_mode_with_an_undefined_sub_mode_is_refused_not_read_as_land() {
    let mut h = H::new();
    h.arm();
    // MAVSDK hold(): PX4 main mode 4 (AUTO), sub mode 4 (LOITER).
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(h.v.mode(), FlightMode::Hold, "armed, it must not land");
    assert_eq!(
        h.cmd(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, 2.0, f32::NAN, 0.0, 0.0, 0.0, 0.0],
            0
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(h.v.mode(), FlightMode::Hold);
}

#[test]
fn standard_modes_and_nav_land_as_ground_stations_send_them() {
    let mut h = H::new();
    h.arm();
    let standard = |h: &mut H, m: f32| h.cmd(MavCmd::MAV_CMD_DO_SET_STANDARD_MODE, p1(m), 0);
    // MISSION (6) needs a mission; POSITION_HOLD (2) etc. are not listed by AVAILABLE_MODES.
    assert_eq!(standard(&mut h, 6.0), MavResult::MAV_RESULT_DENIED);
    for m in [0.0, 1.0, 2.0, 3.0, 8.0, f32::NAN, -7.0] {
        assert_eq!(standard(&mut h, m), MavResult::MAV_RESULT_DENIED, "{m}");
        assert_eq!(h.v.mode(), FlightMode::Hold);
    }
    upload(&mut h, &[item(0, 1.0, 10.0, 0.0)]);
    assert_eq!(standard(&mut h, 6.0), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(h.v.mode(), FlightMode::Mission);
    assert_eq!(standard(&mut h, 7.0), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(h.v.mode(), FlightMode::Land);
    // NAV_LAND while holding lands too.
    h.mode(FlightMode::Hold);
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_NAV_LAND, [0.0; 7], 0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(h.v.mode(), FlightMode::Land);
}

// ---------------------------------------------------------------- "also seen"

#[test]
fn frames_from_system_id_zero_are_not_answered() {
    let mut h = H::new();
    let out = h.from(
        GCS_PEER,
        0,
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            param1: 1.0,
            target_system: 1,
            ..Default::default()
        }),
    );
    assert!(out.is_empty(), "{out:?}");
    let out = h.from(
        GCS_PEER,
        0,
        MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        }),
    );
    assert!(out.is_empty());
}

#[test]
fn preflight_storage_without_a_params_file_is_not_accepted() {
    let mut h = H::new();
    h.v.set_persistence(Persistence::None);
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_PREFLIGHT_STORAGE, p1(1.0), 0),
        MavResult::MAV_RESULT_DENIED
    );
    h.v.set_persistence(Persistence::Unusable("p.toml is a directory".into()));
    assert_eq!(
        h.cmd(MavCmd::MAV_CMD_PREFLIGHT_STORAGE, p1(1.0), 0),
        MavResult::MAV_RESULT_FAILED
    );
    assert!(!h.effects.contains(&Effect::SaveParams));
}

#[test]
fn param_value_is_sent_only_after_the_file_is_written() {
    let mut h = H::new();
    let inbound = gcs_inbound(InboundMessage::Known(param_set("REF_WN", 2.5)));
    let out = h.v.handle(&inbound, h.now, &h.snap);
    assert_eq!(count_id(&out, 22), 0, "PARAM_VALUE before the save");
    assert!(h.v.take_effects().contains(&Effect::SaveParams));
    let out = h.v.params_saved(Ok(()));
    let values = param_values(&out);
    assert_eq!(values.len(), 1);
    assert_eq!((values[0].0.as_str(), values[0].1), ("REF_WN", 2.5));
    // A failed write still releases the value (it is in force; the health monitor says it
    // was not saved).
    h.v.handle(
        &Inbound {
            message: InboundMessage::Known(param_set("REF_WN", 3.0)),
            ..inbound
        },
        h.now,
        &h.snap,
    );
    let out = h.v.params_saved(Err("disk full".into()));
    assert_eq!(count_id(&out, 22), 1);
}

#[test]
fn an_unusable_params_file_is_told_to_every_ground_station() {
    let mut h = H::new();
    h.v.set_persistence(Persistence::Unusable("params.toml is a directory".into()));
    let out = h.send(param_set("REF_WN", 2.5));
    assert_eq!(
        count_id(&out, 22),
        1,
        "the set is in force and acknowledged"
    );
    assert!(
        texts(&out).iter().any(|t| t.contains("NOT saved")),
        "{:?}",
        texts(&out)
    );
    assert!(!h.effects.contains(&Effect::SaveParams));
    h.run(2.0, false);
    let out = h.send(MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    }));
    assert!(texts(&out).iter().any(|t| t.contains("NOT saved")));
}

// ---------------------------------------------------------------- item 7: undefined types

fn invalid(h: &mut H, message: MavMessage, value: u8) -> Vec<(Destination, Outbound)> {
    let inbound = gcs_inbound(InboundMessage::InvalidEnum { message, value });
    h.v.handle(&inbound, h.now, &h.snap)
}

#[test]
fn param_set_with_an_undefined_param_type_is_answered_unchanged() {
    let mut h = H::new();
    for t in [0u8, 11, 200, 255] {
        let out = invalid(&mut h, param_set("REF_WN", 2.5), t);
        let v = param_values(&out);
        assert_eq!(v.len(), 1, "param_type {t}: {out:?}");
        assert_eq!((v[0].0.as_str(), v[0].1), ("REF_WN", 5.0), "unchanged");
        h.run(1.1, false);
    }
    assert_eq!(h.v.params().gains().reference.omega_n, 5.0);
}

#[test]
fn mission_requests_with_an_undefined_mission_type_get_a_mission_ack() {
    let mut h = H::new();
    upload(&mut h, &[item(0, 1.0, 10.0, 0.0)]);
    let requests = [
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 0,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
    ];
    for req in requests {
        for t in [3u8, 7, 200] {
            let out = invalid(&mut h, req.clone(), t);
            let acks: Vec<_> = out
                .iter()
                .filter_map(|(d, o)| match o {
                    Outbound::Patched {
                        message: MavMessage::MISSION_ACK(a),
                        offset: 3,
                        value,
                    } => Some((d.clone(), a.mavtype, *value)),
                    _ => None,
                })
                .collect();
            assert_eq!(
                acks,
                vec![(
                    Destination::Peer(GCS_PEER),
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    t
                )],
                "{req:?} type {t}"
            );
        }
    }
    assert_eq!(h.v.missions().items().len(), 1, "the mission is kept");
}

#[test]
fn envelope_change_leaves_no_active_target_outside_it() {
    let mut h = H::tracking();
    h.send(MavMessage::SET_ATTITUDE_TARGET(setpoint(30.0, 0.0)));
    assert!((h.v.target().0 - 30f64.to_radians()).abs() < 1e-6);
    let out = h.send(param_set("ENV_ELEV_MAX", 20.0));
    assert!(
        (h.v.target().0 - 20f64.to_radians()).abs() < 1e-6,
        "target {:?} left outside the new envelope",
        h.v.target()
    );
    assert!(texts(&out).iter().any(|t| t.contains("envelope")));
    // Travel too, and a mission item uploaded before the envelope shrank is flown inside it.
    h.mode(FlightMode::Hold);
    upload(&mut h, &[item(0, 5.0, 10.0, 700.0)]);
    h.send(param_set("ENV_TRAV_MAX", 360.0));
    assert_eq!(h.mode(FlightMode::Mission), MavResult::MAV_RESULT_ACCEPTED);
    assert!(
        h.v.target().1 <= 360f64.to_radians() + 1e-9,
        "{:?}",
        h.v.target()
    );
}

// ---------------------------------------------------------------- item 5: per-GCS intervals

#[test]
fn one_gcs_cannot_slow_or_silence_another_gcs_telemetry() {
    let mut h = H::new();
    const OTHER: PeerId = 2;
    let set = |h: &mut H, peer: PeerId, us: f32| {
        let out = h.from(
            peer,
            250,
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                param1: 30.0,
                param2: us,
                target_system: 1,
                ..Default::default()
            }),
        );
        ack_of(&out, MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL)
    };
    // The other GCS turns ATTITUDE off, then to 1 Hz, for itself.
    assert_eq!(
        set(&mut h, OTHER, -1.0),
        Some(MavResult::MAV_RESULT_ACCEPTED)
    );
    let out = h.run(2.0, false);
    assert_eq!(count_to(&out, GCS_PEER, 30), 40, "ours stays at 20 Hz");
    assert_eq!(count_to(&out, OTHER, 30), 0);
    assert_eq!(
        set(&mut h, OTHER, 1e6),
        Some(MavResult::MAV_RESULT_ACCEPTED)
    );
    let out = h.run(2.0, false);
    assert_eq!(count_to(&out, GCS_PEER, 30), 40);
    assert_eq!(count_to(&out, OTHER, 30), 2);
    // GET_MESSAGE_INTERVAL answers each its own.
    let get = |h: &mut H, peer: PeerId| {
        let out = h.from(
            peer,
            250,
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL,
                param1: 30.0,
                target_system: 1,
                ..Default::default()
            }),
        );
        msgs(&out).into_iter().find_map(|m| match m {
            MavMessage::MESSAGE_INTERVAL(i) => Some(i.interval_us),
            _ => None,
        })
    };
    assert_eq!(get(&mut h, OTHER), Some(1_000_000));
    assert_eq!(get(&mut h, GCS_PEER), Some(50_000));
    // Forgotten by the link: its override goes, and it would get the default again.
    h.v.peers_forgotten(&[OTHER]);
    let out = h.run(1.0, false);
    assert_eq!(count_to(&out, OTHER, 30), 20);
}
