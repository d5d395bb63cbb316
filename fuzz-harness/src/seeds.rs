//! The starting corpus of every target, from real frames: the golden frames of
//! `protocol/tests/golden/frames.txt` (made by pymavlink) and frames our encoder makes for the
//! sequences ground stations send (parameter sync, mission upload, arming, signing set-up),
//! plus real parameter and mission files.
//!
//! `make-seeds DIR` writes them to `DIR/<target>/<name>` for cargo-fuzz; the bounded test
//! uses [`all`] directly, so it never runs on a stale copy.

#![allow(deprecated)] // MISSION_REQUEST/MISSION_ITEM: ground stations still send them.

use heli_gcs::mission_file::{Step, toml_file, wpl};
use heli_protocol::dialect::*;
use heli_protocol::mavlink::{MavlinkVersion, Message};
use heli_protocol::param_id::encode_param_id;
use heli_protocol::{Encoder, MavMessage, Outbound, SigningKey, station};
use heli_vehicle::params::ParamStore;
use heli_vehicle::params::file;
use heli_vehicle::run::setup::profile_gains;

use crate::rig::{MISSION_MESSAGES, PARAM_MESSAGES};

/// One seed: the target it is for, a file name, the bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Seed {
    /// `datagram`, `params_protocol`, `mission_protocol`, `params_file` or `mission_file`.
    pub target: &'static str,
    /// File name in the corpus directory.
    pub name: String,
    /// The input.
    pub bytes: Vec<u8>,
}

/// The golden frames (name, bytes), parsed from the checked-in hex file.
pub fn golden_frames() -> Vec<(String, Vec<u8>)> {
    let text = include_str!("../../protocol/tests/golden/frames.txt");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| {
            let (name, hex) = l.split_once(' ')?;
            let hex = hex.trim();
            let bytes = (0..hex.len() / 2)
                .map(|i| u8::from_str_radix(hex.get(2 * i..2 * i + 2)?, 16).ok())
                .collect::<Option<Vec<u8>>>()?;
            Some((name.to_string(), bytes))
        })
        .collect()
}

fn param_set(name: &str, value: f32) -> MavMessage {
    let id = encode_param_id(name).expect("a table name");
    station::param_set(id, value, (1, 1))
}

fn command(cmd: MavCmd, p1: f32, p2: f32) -> MavMessage {
    station::command_long(cmd, [p1, p2, 0.0, 0.0, 0.0, 0.0, 0.0], (1, 1), 0)
}

fn attitude_item(seq: u16, hold: f32, elevation: f32, travel: f32) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: hold,
        param2: elevation,
        param4: travel,
        seq,
        command: MavCmd::MAV_CMD_NAV_ATTITUDE_TIME,
        target_system: 1,
        target_component: 1,
        frame: heli_protocol::MavFrameEnum::MAV_FRAME_MISSION,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    })
}

fn mission_count(count: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    })
}

/// Parameter-protocol conversations.
fn param_sessions() -> Vec<(&'static str, Vec<MavMessage>)> {
    let list = MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    });
    let read = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 1,
        param_id: encode_param_id("REF_WN").expect("name"),
    });
    vec![
        ("sync", vec![list.clone(), read]),
        (
            "set_and_store",
            vec![
                param_set("REF_WN", 3.0),
                param_set("CTRL_TYPE", 2.0),
                command(MavCmd::MAV_CMD_PREFLIGHT_STORAGE, 1.0, 0.0),
                list,
            ],
        ),
    ]
}

/// Mission-protocol conversations.
fn mission_sessions() -> Vec<(&'static str, Vec<MavMessage>)> {
    let request_list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    });
    let request = |seq| {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        })
    };
    let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    });
    vec![
        (
            "upload_start",
            vec![
                mission_count(2),
                attitude_item(0, 2.0, 10.0, 45.0),
                attitude_item(1, 3.0, 5.0, 90.0),
                command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
                command(MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0),
            ],
        ),
        (
            "download",
            vec![
                mission_count(1),
                attitude_item(0, 1.0, 0.0, 0.0),
                request_list,
                request(0),
                ack,
            ],
        ),
        (
            "clear",
            vec![MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            })],
        ),
    ]
}

/// A datagram-target input of `frames`, one datagram each, a tick before each.
fn datagram_input(frames: &[Vec<u8>]) -> Vec<u8> {
    let mut out = Vec::new();
    for f in frames {
        out.push(0x80);
        out.extend_from_slice(&(f.len() as u16).to_le_bytes());
        out.extend_from_slice(f);
    }
    out
}

/// A structured-target input of `msgs` from GCS 255/190 on peer 0.
fn structured_input(msgs: &[MavMessage], set: &[u32]) -> Vec<u8> {
    let mut out = Vec::new();
    for m in msgs {
        let Some(sel) = set.iter().position(|id| *id == m.message_id()) else {
            continue;
        };
        let mut buf = [0u8; 255];
        let n = m.ser(MavlinkVersion::V2, &mut buf);
        out.extend_from_slice(&[0x80, sel as u8, 255, 190, n as u8]);
        out.extend_from_slice(&buf[..n]);
    }
    out
}

fn frames_of(msgs: &[MavMessage], key: Option<SigningKey>) -> Vec<Vec<u8>> {
    let mut enc = Encoder::new(255, 190);
    enc.set_signing(key, 0);
    msgs.iter()
        .enumerate()
        .filter_map(|(i, m)| {
            enc.encode(
                &Outbound::Message(m.clone()),
                i as u8,
                1_800_000_000_000_000,
            )
            .ok()
        })
        .collect()
}

/// Every seed of every target.
pub fn all() -> Vec<Seed> {
    let mut seeds = Vec::new();
    let mut add = |target, name: String, bytes| {
        seeds.push(Seed {
            target,
            name,
            bytes,
        })
    };
    let golden = golden_frames();
    for (name, frame) in &golden {
        add(
            "datagram",
            format!("golden_{name}"),
            datagram_input(std::slice::from_ref(frame)),
        );
    }
    add(
        "datagram",
        "golden_all".into(),
        datagram_input(&golden.iter().map(|g| g.1.clone()).collect::<Vec<_>>()),
    );
    for (name, msgs) in param_sessions().into_iter().chain(mission_sessions()) {
        add(
            "datagram",
            format!("session_{name}"),
            datagram_input(&frames_of(&msgs, None)),
        );
    }
    let setup_signing = MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
        initial_timestamp: 0,
        target_system: 1,
        target_component: 1,
        secret_key: [7; 32],
    });
    let key = SigningKey::from_bytes([7; 32]);
    let mut signed = frames_of(&[setup_signing], None);
    signed.extend(frames_of(&[param_set("REF_WN", 2.5)], Some(key)));
    add(
        "datagram",
        "session_signing".into(),
        datagram_input(&signed),
    );
    for (name, msgs) in param_sessions() {
        add(
            "params_protocol",
            name.into(),
            structured_input(&msgs, &PARAM_MESSAGES),
        );
    }
    for (name, msgs) in mission_sessions() {
        add(
            "mission_protocol",
            name.into(),
            structured_input(&msgs, &MISSION_MESSAGES),
        );
    }
    let profile = heli_sim::Profile::builtin("paper").expect("built in");
    let defaults = ParamStore::new(profile_gains(&profile)).to_map();
    add(
        "params_file",
        "defaults.toml".into(),
        file::render(&defaults).into_bytes(),
    );
    add(
        "params_file",
        "mixed.toml".into(),
        b"[params]\nREF_WN = 3.0\nSR_ATTITUDE = 1e6\nNOPE = 1.0\n".to_vec(),
    );
    add(
        "params_file",
        "string_value.toml".into(),
        b"[params]\nREF_WN = \"fast\"\nCTRL_TYPE = 1.0\n".to_vec(),
    );
    let steps = [
        Step::Attitude {
            elevation: 10.0,
            travel: 45.0,
            hold: 5.0,
        },
        Step::Delay { seconds: 2.0 },
        Step::Attitude {
            elevation: -5.5,
            travel: 720.0,
            hold: 0.25,
        },
    ];
    let mut toml = vec![0u8];
    toml.extend_from_slice(toml_file::render(&steps).as_bytes());
    add("mission_file", "mission.toml".into(), toml);
    let mut w = vec![1u8];
    w.extend_from_slice(wpl::render(&steps).as_bytes());
    add("mission_file", "mission.waypoints".into(), w);
    seeds
}
