//! Unit tests of the link's pure core: no sockets, time passed in.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use crate::dialect::{COMMAND_LONG_DATA, HEARTBEAT_DATA, MavCmd, MavMessage};
use crate::mavlink::{self, MavHeader};
use crate::signing::Verifier;
use crate::{Encoder, Outbound, SigningKey, parse_datagram};

use super::core::{Admitted, LinkCore, addressed_to};
use super::{Destination, InboundMessage, LinkConfig};
use crate::endpoint::Endpoint;

const UNIX_US: u64 = 1_750_000_000_000_000;

fn addr(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

fn config(signing: Option<SigningKey>) -> LinkConfig {
    let mut cfg = LinkConfig::new(vec![
        Endpoint::UdpIn(addr(14560)),
        Endpoint::UdpOut(addr(14550)),
    ]);
    cfg.signing = signing;
    // The core only asks whether a log is open; it never touches the file.
    cfg.tlog = Some(std::path::PathBuf::from("core-test.tlog"));
    cfg
}

fn key() -> SigningKey {
    SigningKey::from_bytes([0x42; 32])
}

fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
}

fn command(cmd: MavCmd, target_system: u8, target_component: u8) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: cmd,
        target_system,
        target_component,
        ..Default::default()
    })
}

/// A ground station's frame (255/190), signed with `key` if given.
/// An unsigned ground-station HEARTBEAT (sequence 0) from `from`, on socket `endpoint`.
fn heartbeat_from(core: &mut LinkCore, endpoint: usize, from: SocketAddr, at: Instant) -> Admitted {
    core.on_datagram(
        endpoint,
        from,
        &gcs_frame(&heartbeat(), None, 0),
        at,
        UNIX_US,
    )
}

fn gcs_frame(m: &MavMessage, key: Option<SigningKey>, seq: u8) -> Vec<u8> {
    let mut enc = Encoder::new(255, 190);
    enc.set_signing(key, 0);
    enc.encode(
        &Outbound::Message(m.clone()),
        seq,
        UNIX_US + u64::from(seq) * 10,
    )
    .expect("encodes")
}

#[test]
fn addressing_rule() {
    assert!(addressed_to(None, None, 1, 1));
    assert!(addressed_to(Some(0), Some(0), 1, 1));
    assert!(addressed_to(Some(1), None, 1, 1));
    assert!(addressed_to(Some(1), Some(1), 1, 1));
    assert!(!addressed_to(Some(2), Some(1), 1, 1));
    assert!(!addressed_to(Some(1), Some(5), 1, 1));
    assert!(addressed_to(Some(0), Some(1), 1, 1));
}

#[test]
fn heartbeat_makes_a_peer_that_gets_telemetry_with_its_own_sequence() {
    let t0 = Instant::now();
    let mut core = LinkCore::new(&config(None));
    let r = heartbeat_from(&mut core, 0, addr(5000), t0);
    assert_eq!(r.inbound.len(), 1);
    let peer = r.inbound[0].peer;
    assert!(!r.inbound[0].signed);
    assert_eq!(r.inbound[0].header.system_id, 255);
    let out = Outbound::Message(heartbeat());
    let first = core.plan_send(Destination::All, &out, UNIX_US);
    let to: Vec<(usize, SocketAddr)> = first
        .datagrams
        .iter()
        .map(|d| (d.endpoint, d.addr))
        .collect();
    assert_eq!(to, vec![(1, addr(14550)), (0, addr(5000))]);
    core.plan_send(Destination::Peer(peer), &out, UNIX_US);
    let third = core.plan_send(Destination::All, &out, UNIX_US);
    let seqs: Vec<u8> = third.datagrams.iter().map(|d| d.bytes[4]).collect();
    assert_eq!(seqs, vec![1, 2], "udpout target saw 2 frames, the peer 3");
    for d in &third.datagrams {
        let [Ok(f)] = &parse_datagram(&d.bytes)[..] else {
            panic!()
        };
        assert_eq!((f.header.system_id, f.header.component_id), (1, 1));
        assert!(!f.signed);
    }
    assert!(third.tlog.is_some());
}

#[test]
fn garbage_and_truncated_frames_are_counted_and_create_no_peer() {
    let t0 = Instant::now();
    let mut core = LinkCore::new(&config(None));
    let hb = gcs_frame(&heartbeat(), None, 0);
    core.on_datagram(0, addr(5000), b"hello, not mavlink", t0, UNIX_US);
    core.on_datagram(0, addr(5000), &hb[..hb.len() - 3], t0, UNIX_US);
    assert_eq!(core.stats().dropped_garbage, 2);
    assert_eq!(core.peers().all().count(), 1, "only the udpout target");
    // Junk before a good frame in the same datagram costs nothing.
    let mut d = b"junk".to_vec();
    d.extend_from_slice(&hb);
    assert_eq!(
        core.on_datagram(0, addr(5000), &d, t0, UNIX_US)
            .inbound
            .len(),
        1
    );
}

#[test]
fn mavlink1_frames_are_accepted() {
    let mut v1 = Vec::new();
    let h = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 3,
    };
    mavlink::write_v1_msg(&mut v1, h, &heartbeat()).expect("writes");
    let mut core = LinkCore::new(&config(None));
    let r = core.on_datagram(0, addr(5000), &v1, Instant::now(), UNIX_US);
    assert!(matches!(&r.inbound[..], [i] if i.header.sequence == 3));
}

#[test]
fn messages_for_other_systems_or_components_are_dropped() {
    let t0 = Instant::now();
    let mut core = LinkCore::new(&config(None));
    let arm = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;
    for (ts, tc, delivered) in [
        (2, 1, false),
        (1, 5, false),
        (0, 0, true),
        (1, 1, true),
        (1, 0, true),
    ] {
        let r = core.on_datagram(
            0,
            addr(5000),
            &gcs_frame(&command(arm, ts, tc), None, 0),
            t0,
            UNIX_US,
        );
        assert_eq!(r.inbound.len(), usize::from(delivered), "target {ts}/{tc}");
    }
    assert_eq!(core.stats().dropped_other_target, 2);
    // Our own ids coming back (a looping router) are never acted on.
    let mut own = Encoder::new(1, 1);
    let echo = own
        .encode(&Outbound::Message(heartbeat()), 0, UNIX_US)
        .expect("encodes");
    assert!(
        core.on_datagram(0, addr(5000), &echo, t0, UNIX_US)
            .inbound
            .is_empty()
    );
}

#[test]
fn unknown_commands_surface_for_an_unsupported_ack() {
    // COMMAND_LONG with MAV_CMD 60123: build it raw, the dialect cannot type it.
    let mut payload = vec![0u8; 28];
    payload.extend_from_slice(&60123u16.to_le_bytes());
    payload.extend_from_slice(&[1, 1]);
    let frame = |p: &[u8]| crate::encode::encode_v2_frame(255, 190, 0, 76, p, 152, None);
    let mut core = LinkCore::new(&config(None));
    let r = core.on_datagram(0, addr(5000), &frame(&payload), Instant::now(), UNIX_US);
    assert_eq!(
        r.inbound[0].message,
        InboundMessage::UnknownCommand {
            command: 60123,
            target_system: 1,
            target_component: 1
        }
    );
    payload[30] = 9; // for system 9
    let r = core.on_datagram(0, addr(5000), &frame(&payload), Instant::now(), UNIX_US);
    assert!(r.inbound.is_empty());
    assert_eq!(core.stats().dropped_other_target, 1);
}

#[test]
fn signing_refuses_unsigned_and_wrong_key_and_gates_telemetry() {
    let t0 = Instant::now();
    let mut core = LinkCore::new(&config(Some(key())));
    let arm = command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1, 1);
    // Unsigned command: dropped. Unsigned heartbeat: delivered, but no telemetry for that peer.
    assert!(
        core.on_datagram(0, addr(5000), &gcs_frame(&arm, None, 0), t0, UNIX_US)
            .inbound
            .is_empty()
    );
    let r = core.on_datagram(
        0,
        addr(5000),
        &gcs_frame(&heartbeat(), None, 1),
        t0,
        UNIX_US,
    );
    let peer = r.inbound[0].peer;
    assert!(!r.inbound[0].signed);
    let out = Outbound::Message(heartbeat());
    let to: Vec<SocketAddr> = core
        .plan_send(Destination::All, &out, UNIX_US)
        .datagrams
        .iter()
        .map(|d| d.addr)
        .collect();
    assert_eq!(to, vec![addr(14550)], "only the configured udpout target");
    assert!(
        core.plan_send(Destination::Peer(peer), &out, UNIX_US)
            .datagrams
            .is_empty()
    );
    // Wrong key: dropped.
    let wrong = gcs_frame(&arm, Some(SigningKey::from_bytes([1; 32])), 2);
    assert!(
        core.on_datagram(0, addr(5000), &wrong, t0, UNIX_US)
            .inbound
            .is_empty()
    );
    // Right key: delivered, authenticated, and now the peer gets telemetry (signed).
    let good = gcs_frame(&arm, Some(key()), 3);
    let r = core.on_datagram(0, addr(5000), &good, t0, UNIX_US);
    assert!(matches!(&r.inbound[..], [i] if i.signed && i.peer == peer));
    // Replay of the same frame: dropped.
    assert!(
        core.on_datagram(0, addr(5000), &good, t0, UNIX_US)
            .inbound
            .is_empty()
    );
    let s = core.stats();
    assert_eq!((s.dropped_unsigned, s.dropped_bad_signature), (1, 2));
    let planned = core.plan_send(Destination::All, &out, UNIX_US);
    assert_eq!(planned.datagrams.len(), 2);
    let mut verifier = Verifier::new();
    for d in &planned.datagrams {
        let [Ok(f)] = &parse_datagram(&d.bytes)[..] else {
            panic!()
        };
        assert!(f.signed);
        let now = crate::signing::signing_timestamp(UNIX_US);
        assert_eq!(verifier.verify(&key(), f, now), Ok(()));
    }
    // The tlog record has no signature.
    let rec = planned.tlog.expect("logged");
    assert_eq!(rec[8 + 2] & 1, 0, "signed flag cleared");
    assert_eq!(rec.len(), 8 + planned.datagrams[0].bytes.len() - 13);
    // A new key: everyone must authenticate again.
    core.set_signing(Some(SigningKey::from_bytes([3; 32])));
    assert_eq!(
        core.plan_send(Destination::All, &out, UNIX_US)
            .datagrams
            .len(),
        1
    );
    // No key: everyone gets telemetry, unsigned.
    core.set_signing(None);
    let planned = core.plan_send(Destination::All, &out, UNIX_US);
    assert_eq!(planned.datagrams.len(), 2);
    assert!(planned.datagrams.iter().all(|d| d.bytes[2] == 0));
}

#[test]
fn received_frames_are_logged_without_signature() {
    let mut core = LinkCore::new(&config(Some(key())));
    let signed = gcs_frame(&heartbeat(), Some(key()), 0);
    let r = core.on_datagram(0, addr(5000), &signed, Instant::now(), 77);
    assert_eq!(r.tlog_records, 1);
    assert_eq!(&r.tlog[..8], &77u64.to_be_bytes());
    assert_eq!(r.tlog.len(), 8 + signed.len() - 13);
    let [Ok(f)] = &parse_datagram(&r.tlog[8..])[..] else {
        panic!()
    };
    assert!(!f.signed && f.message.is_ok());
}

#[test]
fn silent_peers_are_forgotten() {
    let t0 = Instant::now();
    let mut core = LinkCore::new(&config(None));
    let r = heartbeat_from(&mut core, 0, addr(5000), t0);
    let peer = r.inbound[0].peer;
    core.expire(t0 + Duration::from_secs(9));
    assert!(core.peers().get(peer).is_some());
    core.expire(t0 + Duration::from_secs(11));
    assert!(core.peers().get(peer).is_none());
    let out = Outbound::Message(heartbeat());
    assert!(
        core.plan_send(Destination::Peer(peer), &out, UNIX_US)
            .datagrams
            .is_empty()
    );
    assert_eq!(core.stats().dropped_no_peer, 1);
}

#[test]
fn the_audience_is_whoever_a_message_to_all_would_reach() {
    let t0 = Instant::now();
    let udpin_only = |signing| {
        LinkCore::new(&LinkConfig {
            signing,
            ..LinkConfig::new(vec![Endpoint::UdpIn(addr(14560))])
        })
    };
    // A udpout target is always an audience.
    assert!(LinkCore::new(&config(None)).has_audience());
    let mut core = udpin_only(None);
    assert!(!core.has_audience());
    core.on_datagram(
        0,
        addr(5000),
        &gcs_frame(&heartbeat(), None, 0),
        t0,
        UNIX_US,
    );
    assert!(core.has_audience());
    core.expire(t0 + Duration::from_secs(11));
    assert!(!core.has_audience());
    assert_eq!(core.take_forgotten().len(), 1);
    // Under signing, an unsigned (allowed) heartbeat makes a peer that gets nothing.
    let mut core = udpin_only(Some(key()));
    core.on_datagram(
        0,
        addr(5000),
        &gcs_frame(&heartbeat(), None, 0),
        t0,
        UNIX_US,
    );
    assert!(!core.has_audience());
    let signed = gcs_frame(&heartbeat(), Some(key()), 1);
    core.on_datagram(0, addr(5000), &signed, t0, UNIX_US);
    assert!(core.has_audience());
}

#[test]
fn datagrams_on_a_udpout_socket_belong_to_its_target() {
    let mut core = LinkCore::new(&config(None));
    let r = heartbeat_from(&mut core, 1, addr(14550), Instant::now());
    assert_eq!(
        r.inbound[0].peer,
        core.peers().target_of(1).expect("udpout target")
    );
    assert_eq!(core.peers().all().count(), 1, "no udpin peer was made");
}

#[test]
fn setup_signing_never_reaches_the_log() {
    use crate::dialect::SETUP_SIGNING_DATA;
    let mut core = LinkCore::new(&config(Some(key())));
    let setup = MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
        target_system: 1,
        target_component: 1,
        secret_key: [0x42; 32],
        initial_timestamp: 1,
    });
    let r = core.on_datagram(
        0,
        addr(5000),
        &gcs_frame(&setup, Some(key()), 0),
        Instant::now(),
        UNIX_US,
    );
    assert_eq!(r.inbound.len(), 1, "delivered to the state machine");
    assert!(r.tlog.is_empty(), "but not logged");
    let planned = core.plan_send(Destination::All, &Outbound::Message(setup), UNIX_US);
    assert!(!planned.datagrams.is_empty());
    assert!(planned.tlog.is_none());
}

#[test]
fn param_set_and_mission_requests_with_undefined_types_still_surface() {
    use crate::dialect::{MISSION_COUNT_DATA, PARAM_SET_DATA};
    use crate::enum_repair::with_raw_byte;
    use mavlink::Message;
    let ser = |m: &MavMessage| {
        let mut buf = [0u8; 255];
        let n = m.ser(mavlink::MavlinkVersion::V2, &mut buf);
        buf[..n].to_vec()
    };
    let frame = |id: u32, p: &[u8]| {
        crate::encode::encode_v2_frame(255, 190, 0, id, p, MavMessage::extra_crc(id), None)
    };
    let set = ser(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: 2.0,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    let count = ser(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 3,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    let mut core = LinkCore::new(&config(None));
    for (id, payload, offset) in [(23, &set, 22), (44, &count, 4)] {
        for bad in [0u8, 11, 200, 255] {
            if id == 44 && (bad == 0 || bad == 255) {
                continue; // MISSION and ALL are defined mission types
            }
            let p = with_raw_byte(payload, offset, bad);
            let r = core.on_datagram(0, addr(5000), &frame(id, &p), Instant::now(), UNIX_US);
            assert_eq!(r.inbound.len(), 1, "id {id} byte {bad}");
            match &r.inbound[0].message {
                InboundMessage::InvalidEnum { message, value } => {
                    assert_eq!((message.message_id(), *value), (id, bad));
                }
                other => panic!("{other:?}"),
            }
        }
    }
    assert_eq!(core.stats().dropped_undecodable, 0);
}

#[test]
fn without_a_log_no_records_are_built() {
    let mut cfg = config(None);
    cfg.tlog = None;
    let mut core = LinkCore::new(&cfg);
    let r = core.on_datagram(
        0,
        addr(5000),
        &gcs_frame(&heartbeat(), None, 0),
        Instant::now(),
        UNIX_US,
    );
    assert_eq!(r.inbound.len(), 1);
    assert!(r.tlog.is_empty());
    let planned = core.plan_send(Destination::All, &Outbound::Message(heartbeat()), UNIX_US);
    assert_eq!(planned.datagrams.len(), 2);
    assert!(planned.tlog.is_none());
}

#[test]
fn frames_of_refused_peers_are_still_logged() {
    let t0 = Instant::now();
    let mut core = LinkCore::new(&config(None));
    for port in 0..super::peers::MAX_PEERS as u16 {
        heartbeat_from(&mut core, 0, addr(6000 + port), t0);
    }
    let r = heartbeat_from(&mut core, 0, addr(5999), t0);
    assert!(r.inbound.is_empty(), "the table is full of active peers");
    assert_eq!(core.stats().refused_peers, 1);
    assert_eq!(r.tlog_records, 1, "but the frame is in the log");
}

fn ground_station(signing: Option<SigningKey>) -> LinkCore {
    let mut cfg = LinkConfig::ground_station(vec![Endpoint::UdpIn(addr(14550))], 255, 190);
    cfg.signing = signing;
    LinkCore::new(&cfg)
}

/// The vehicle's frame (1/1), signed with `key` if given.
fn vehicle_frame(m: &MavMessage, key: Option<SigningKey>, seq: u8, unix_us: u64) -> Vec<u8> {
    let mut enc = Encoder::new(1, 1);
    enc.set_signing(key, 0);
    enc.encode(&Outbound::Message(m.clone()), seq, unix_us)
        .expect("encodes")
}

#[test]
fn ground_station_without_a_key_takes_everything_and_filters_no_target() {
    use super::Refused;
    let mut gcs = ground_station(None);
    let t0 = Instant::now();
    let other = command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 7, 7);
    for m in [heartbeat(), other] {
        let r = gcs.on_datagram(
            0,
            addr(14560),
            &vehicle_frame(&m, Some(key()), 0, UNIX_US),
            t0,
            UNIX_US,
        );
        assert!(matches!(&r.inbound[..], [i] if i.message == InboundMessage::Known(m.clone())));
    }
    // A frame the dialect cannot decode is delivered for the link-quality figures.
    let unknown = crate::encode::encode_v2_frame(1, 1, 0, 60_000, &[1, 2, 3], 0, None);
    let r = gcs.on_datagram(0, addr(14560), &unknown, t0, UNIX_US);
    assert!(matches!(
        &r.inbound[..],
        [i] if i.message == InboundMessage::Undecoded { msg_id: 60_000 }
    ));
    assert_eq!(gcs.take_refused(), Vec::<Refused>::new());
}

#[test]
fn ground_station_with_a_key_refuses_unsigned_heartbeats_and_bad_signatures() {
    use super::Refusal;
    use crate::dialect::RADIO_STATUS_DATA;
    let t0 = Instant::now();
    let mut gcs = ground_station(Some(key()));
    let from = addr(14560);
    let unsigned = gcs.on_datagram(
        0,
        from,
        &vehicle_frame(&heartbeat(), None, 0, UNIX_US),
        t0,
        UNIX_US,
    );
    assert!(
        unsigned.inbound.is_empty(),
        "no unsigned HEARTBEAT for a ground station"
    );
    // A radio's RADIO_STATUS is the one unsigned message taken.
    let radio = MavMessage::RADIO_STATUS(RADIO_STATUS_DATA::default());
    let r = gcs.on_datagram(
        0,
        from,
        &vehicle_frame(&radio, None, 1, UNIX_US),
        t0,
        UNIX_US,
    );
    assert_eq!(r.inbound.len(), 1);
    let wrong = SigningKey::from_bytes([7; 32]);
    let forged = vehicle_frame(&heartbeat(), Some(wrong), 2, UNIX_US);
    assert!(
        gcs.on_datagram(0, from, &forged, t0, UNIX_US)
            .inbound
            .is_empty()
    );
    let good = vehicle_frame(&heartbeat(), Some(key()), 3, UNIX_US);
    assert_eq!(
        gcs.on_datagram(0, from, &good, t0, UNIX_US).inbound.len(),
        1
    );
    assert!(
        gcs.on_datagram(0, from, &good, t0, UNIX_US)
            .inbound
            .is_empty(),
        "replay"
    );
    // A stream a minute stale is refused.
    let stale = vehicle_frame(&heartbeat(), Some(key()), 4, UNIX_US - 120_000_000);
    let mut fresh = ground_station(Some(key()));
    assert!(
        fresh
            .on_datagram(0, from, &stale, t0, UNIX_US)
            .inbound
            .is_empty()
    );
    let why: Vec<Refusal> = gcs.take_refused().iter().map(|r| r.refusal).collect();
    assert_eq!(
        why,
        vec![
            Refusal::Unsigned,
            Refusal::BadSignature,
            Refusal::BadSignature
        ]
    );
    assert!(gcs.take_refused().is_empty(), "taken once");
    assert_eq!(gcs.stats().dropped_unsigned, 1);
    assert_eq!(gcs.stats().dropped_bad_signature, 2);
}
