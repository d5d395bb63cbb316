//! Properties of the datagram parser: hostile bytes never panic and are accounted for exactly;
//! how frames are grouped into datagrams never changes which frames are found; junk in one
//! datagram never costs a frame in another.

use heli_protocol::dialect::{
    ATTITUDE_DATA, COMMAND_LONG_DATA, HEARTBEAT_DATA, MavCmd, MavMessage, PARAM_VALUE_DATA,
};
use heli_protocol::encode::{SignWith, encode_v2_frame};
use heli_protocol::frame::Frame;
use heli_protocol::{Encoder, tlog};
use heli_protocol::{FrameError, MavHeader, MavlinkVersion, Outbound, SigningKey, parse_datagram};
use mavlink::Message;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// Fixed seed: the suite is deterministic (a failing case still prints its inputs).
fn config() -> Config {
    Config {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x4845_4c49),
        failure_persistence: None,
        ..Config::default()
    }
}

fn error_len(e: &FrameError) -> usize {
    match e {
        FrameError::Garbage { len, .. }
        | FrameError::Truncated { len, .. }
        | FrameError::BadCrc { len, .. }
        | FrameError::UnsupportedFlags { len, .. } => *len,
    }
}

fn sample_message(kind: u8, x: f32, n: u32) -> MavMessage {
    match kind % 4 {
        0 => MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: n,
            ..Default::default()
        }),
        1 => MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: n,
            roll: x,
            yaw: -x,
            ..Default::default()
        }),
        2 => MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            param2: x,
            target_system: 1,
            ..Default::default()
        }),
        _ => MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: x,
            param_index: (n % 100) as u16,
            param_count: 100,
            ..Default::default()
        }),
    }
}

fn v1_frame(m: &MavMessage, seq: u8) -> Vec<u8> {
    let mut out = Vec::new();
    let header = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: seq,
    };
    mavlink::write_v1_msg(&mut out, header, m).expect("writes to a Vec");
    out
}

/// Frames of both versions, some signed.
fn frames_strategy() -> impl Strategy<Value = Vec<Vec<u8>>> {
    let one = (
        any::<u8>(),
        -10.0f32..10.0,
        any::<u32>(),
        any::<u8>(),
        0u8..3,
    )
        .prop_map(|(kind, x, n, seq, how)| {
            let m = sample_message(kind, x, n);
            let key = SigningKey::from_bytes([9; 32]);
            let mut payload = [0u8; 255];
            let len = m.ser(MavlinkVersion::V2, &mut payload);
            match how {
                0 => v1_frame(&m, seq),
                1 => encode_v2_frame(
                    1,
                    1,
                    seq,
                    m.message_id(),
                    &payload[..len],
                    MavMessage::extra_crc(m.message_id()),
                    None,
                ),
                _ => encode_v2_frame(
                    1,
                    1,
                    seq,
                    m.message_id(),
                    &payload[..len],
                    MavMessage::extra_crc(m.message_id()),
                    Some(SignWith {
                        key: &key,
                        link_id: 2,
                        timestamp: u64::from(n),
                    }),
                ),
            }
        });
    prop::collection::vec(one, 1..12)
}

/// How many bytes of `datagram` its parse accounts for (frames and errors).
fn covered(datagram: &[u8]) -> usize {
    parse_datagram(datagram)
        .iter()
        .map(|r| match r {
            Ok(f) => f.raw.len(),
            Err(e) => error_len(e),
        })
        .sum()
}

fn ok_frames(datagram: &[u8]) -> Vec<Frame> {
    parse_datagram(datagram)
        .into_iter()
        .filter_map(Result::ok)
        .collect()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_bytes_never_panic_and_are_tiled_exactly(bytes in prop::collection::vec(any::<u8>(), 0..700)) {
        prop_assert_eq!(covered(&bytes), bytes.len());
    }

    #[test]
    fn stx_heavy_bytes_never_panic(bytes in prop::collection::vec(
        prop_oneof![Just(0xFDu8), Just(0xFEu8), Just(0u8), any::<u8>()], 0..700)) {
        prop_assert_eq!(covered(&bytes), bytes.len());
    }

    #[test]
    fn every_grouping_into_datagrams_yields_the_same_frames(
        frames in frames_strategy(),
        cuts in prop::collection::vec(any::<bool>(), 12),
    ) {
        // One datagram holding everything...
        let all: Vec<u8> = frames.concat();
        let whole: Vec<Vec<u8>> = ok_frames(&all).into_iter().map(|f| f.raw).collect();
        prop_assert_eq!(&whole, &frames);
        // ...and the same frames grouped into datagrams at arbitrary frame boundaries.
        let mut datagrams: Vec<Vec<u8>> = vec![Vec::new()];
        for (i, f) in frames.iter().enumerate() {
            if i > 0 && cuts[i % cuts.len()] {
                datagrams.push(Vec::new());
            }
            datagrams.last_mut().expect("non-empty").extend_from_slice(f);
        }
        let grouped: Vec<Vec<u8>> = datagrams.iter()
            .flat_map(|d| ok_frames(d)).map(|f| f.raw).collect();
        prop_assert_eq!(&grouped, &frames);
    }

    #[test]
    fn junk_datagrams_cost_nothing_elsewhere(
        frames in frames_strategy(),
        junk in prop::collection::vec(any::<u8>(), 1..300),
        cut in 0usize..64,
    ) {
        // A truncated frame or junk in its own datagram, between whole ones.
        let first = &frames[0];
        let truncated = &first[..cut.min(first.len() - 1)];
        let mut found = Vec::new();
        for d in [truncated, &junk[..], &frames.concat()[..], truncated] {
            found.extend(ok_frames(d).into_iter().map(|f| f.raw));
        }
        // The junk datagram may by chance contain frames of its own; the real ones must all
        // be there, in order, after whatever the junk produced.
        prop_assert!(found.ends_with(&frames));
    }

    #[test]
    fn frame_behind_junk_without_stx_is_found(
        frames in frames_strategy(),
        junk in prop::collection::vec(any::<u8>().prop_filter("no STX", |b| *b != 0xFD && *b != 0xFE), 1..100),
    ) {
        let mut d = junk.clone();
        d.extend_from_slice(&frames.concat());
        let parsed = parse_datagram(&d);
        let starts_with_junk = matches!(parsed[0], Err(FrameError::Garbage { offset: 0, len }) if len == junk.len());
        prop_assert!(starts_with_junk, "{:?}", parsed[0]);
        let found: Vec<Vec<u8>> = parsed.into_iter().filter_map(Result::ok).map(|f| f.raw).collect();
        prop_assert_eq!(found, frames);
    }

    #[test]
    fn stripped_frames_stay_valid(frames in frames_strategy()) {
        for f in &frames {
            let stripped = tlog::strip_signature(f);
            let parsed = ok_frames(&stripped);
            prop_assert_eq!(parsed.len(), 1);
            prop_assert!(!parsed[0].signed);
            let original = ok_frames(f);
            prop_assert_eq!(&parsed[0].message, &original[0].message);
        }
    }

    #[test]
    fn encoder_output_parses_back(
        kind in any::<u8>(), x in -10.0f32..10.0, n in any::<u32>(), seq in any::<u8>(),
        signed in any::<bool>(), clock in any::<u64>(),
    ) {
        let m = sample_message(kind, x, n);
        let mut enc = Encoder::new(3, 1);
        if signed {
            enc.set_signing(Some(SigningKey::from_bytes([5; 32])), 1);
        }
        let bytes = enc.encode(&Outbound::Message(m.clone()), seq, clock).expect("encodes");
        let parsed = ok_frames(&bytes);
        prop_assert_eq!(parsed.len(), 1);
        prop_assert_eq!(parsed[0].header.system_id, 3);
        prop_assert_eq!(parsed[0].header.sequence, seq);
        prop_assert_eq!(parsed[0].signed, signed);
        prop_assert_eq!(parsed[0].message.as_ref().ok(), Some(&m));
    }
}

#[test]
fn unknown_message_id_is_surfaced_with_its_payload() {
    // Message id 0xABCDEF is not in the dialect: the CRC cannot be checked, but the frame is
    // returned so a caller can see what arrived.
    let frame = encode_v2_frame(9, 9, 0, 0xAB_CDEF, &[1, 2, 3], 0, None);
    let parsed = parse_datagram(&frame);
    let [Ok(f)] = &parsed[..] else {
        panic!("{parsed:?}")
    };
    assert!(!f.crc_checked);
    assert_eq!(f.msg_id, 0xAB_CDEF);
    assert_eq!(f.payload(), &[1, 2, 3]);
    assert!(matches!(
        f.message,
        Err(heli_protocol::DecodeError::UnknownMessage { id: 0xAB_CDEF })
    ));
}

#[test]
fn junk_that_looks_like_an_unknown_frame_does_not_swallow_a_real_one() {
    // 0xFD, length 40, then bytes that make an unknown id: its claimed span covers the
    // heartbeat that follows, which must win.
    let hb = Encoder::new(1, 1)
        .encode(&Outbound::Message(sample_message(0, 0.0, 1)), 0, 0)
        .expect("encodes");
    let mut d = vec![0xFD, 40, 0, 0, 0, 1, 1, 0xEE, 0xEE, 0xEE];
    d.extend_from_slice(&hb);
    d.extend_from_slice(&[0; 40]);
    let found: Vec<Vec<u8>> = ok_frames(&d).into_iter().map(|f| f.raw).collect();
    assert_eq!(found, vec![hb]);
}

#[test]
fn bad_crc_and_truncation_are_reported() {
    let mut hb = Encoder::new(1, 1)
        .encode(&Outbound::Message(sample_message(0, 0.0, 1)), 0, 0)
        .expect("encodes");
    let n = hb.len();
    assert!(matches!(
        &parse_datagram(&hb[..n - 1])[..],
        [Err(FrameError::Truncated { offset: 0, .. })]
    ));
    hb[n - 1] ^= 1;
    assert!(matches!(
        &parse_datagram(&hb)[..],
        [Err(FrameError::BadCrc { offset: 0, msg_id: 0, len })] if *len == n
    ));
    assert!(parse_datagram(&[]).is_empty());
}

#[test]
fn unsupported_incompat_flags_are_refused() {
    let m = sample_message(0, 0.0, 1);
    let mut payload = [0u8; 255];
    let len = m.ser(MavlinkVersion::V2, &mut payload);
    let mut f = encode_v2_frame(1, 1, 0, 0, &payload[..len], MavMessage::extra_crc(0), None);
    f[2] = 0x04;
    // Recompute the CRC so only the flag is wrong.
    let crc_end = f.len() - 2;
    let crc = mavlink::calculate_crc(&f[1..crc_end], MavMessage::extra_crc(0));
    f[crc_end..].copy_from_slice(&crc.to_le_bytes());
    assert!(matches!(
        &parse_datagram(&f)[..],
        [Err(FrameError::UnsupportedFlags { flags: 4, .. })]
    ));
}

#[test]
fn raw_command_ack_for_an_unknown_command() {
    let mut enc = Encoder::new(1, 1);
    let ack = Outbound::RawCommandAck {
        command: 60123,
        result: 3,
        target_system: 255,
        target_component: 190,
    };
    let bytes = enc.encode(&ack, 4, 0).expect("fits");
    let [Ok(f)] = &parse_datagram(&bytes)[..] else {
        panic!()
    };
    assert_eq!(f.msg_id, 77);
    assert!(f.crc_checked, "CRC_EXTRA of COMMAND_ACK applied");
    assert_eq!(&f.payload()[..3], &[0xDB, 0xEA, 3]);
    assert_eq!(&f.payload()[8..], &[255, 190]);
    // A known command id decodes as a typed COMMAND_ACK.
    let known = Outbound::RawCommandAck {
        command: 400,
        result: 0,
        target_system: 0,
        target_component: 0,
    };
    let bytes = enc.encode(&known, 5, 0).expect("fits");
    let [Ok(f)] = &parse_datagram(&bytes)[..] else {
        panic!()
    };
    assert!(
        matches!(&f.message, Ok(MavMessage::COMMAND_ACK(a)) if a.command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM)
    );
    assert!(
        enc.encode(
            &Outbound::RawCommandAck {
                command: 70_000,
                result: 3,
                target_system: 0,
                target_component: 0
            },
            0,
            0
        )
        .is_err()
    );
}

#[test]
fn signing_timestamps_rise_even_when_the_clock_stalls() {
    let mut enc = Encoder::new(1, 1);
    enc.set_signing(Some(SigningKey::from_bytes([1; 32])), 0);
    let m = Outbound::Message(sample_message(0, 0.0, 0));
    let unix_us = 1_750_000_000_000_000;
    let ts: Vec<u64> = (0..3)
        .map(|i| {
            let b = enc.encode(&m, i, unix_us).expect("encodes");
            ok_frames(&b)[0].signature().expect("signed").timestamp
        })
        .collect();
    let base = heli_protocol::signing::signing_timestamp(unix_us);
    assert_eq!(ts, vec![base, base + 1, base + 2]);
}
