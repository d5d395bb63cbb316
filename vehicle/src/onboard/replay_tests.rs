//! Record and replay: a flight's inbound frames, recorded in a `.tlog` together with the
//! plant's seed, reproduce through a fresh core the same outbound frames and the same
//! trajectory bit for bit.
//!
//! The recording is driven the way `heli-vehicle run` drives the core: each message is
//! handed to [`VehicleCore::handle`] as it arrives between ticks, and the `.tlog` record is
//! stamped with the vehicle time it is handled at (the Unix epoch of vehicle time 0 plus
//! that time). The replay reads the `.tlog` back and gives each tick's frames to
//! [`VehicleCore::step`] as its [`Inputs::inbound`]: the two timings must agree.
//!
//! SETUP_SIGNING is never written to a `.tlog` (it carries the key), so a session that
//! changes keys cannot be replayed from its log; this flight does not.

use super::*;
use crate::link::core::LinkCore;
use crate::link::{Endpoint, LinkConfig};
use crate::params::ParamStore;
use crate::plant::{Plant, SimPlant};
use crate::run::setup::profile_gains;
use heli_protocol::dialect::*;
use heli_protocol::param_id::encode_param_id;
use heli_protocol::{Encoder, MavMessage, Outbound, station};
use std::net::SocketAddr;
use std::time::{Duration, Instant};

const DT: f64 = 0.01;
/// Vehicle time per tick, µs (the `.tlog` stamps are whole ticks).
const TICK_US: u64 = 10_000;
const TICKS: u64 = 1500;
const EPOCH_US: u64 = 1_700_000_000_000_000;
const SEED: u64 = 7;

fn gcs_addr() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 14550))
}

fn command(command: MavCmd, p: [f32; 3]) -> MavMessage {
    let params = [p[0], p[1], p[2], 0.0, 0.0, 0.0, 0.0];
    station::command_long(command, params, (1, 1), 0)
}

fn setpoint(elev_deg: f64, travel_deg: f64) -> MavMessage {
    let (e, t) = (elev_deg.to_radians(), travel_deg.to_radians());
    MavMessage::SET_ATTITUDE_TARGET(station::attitude_target(e, t, (1, 1), 0))
}

fn param_set(name: &str, v: f32) -> MavMessage {
    let id = encode_param_id(name).expect("a parameter name");
    station::param_set(id, v, (1, 1))
}

/// What the ground station sends to be handled at tick `k`: a heartbeat each second, and
/// arm, TRACK, set-points, a reference retune, a controller switch, LAND.
fn script(k: u64) -> Vec<MavMessage> {
    let mut m = Vec::new();
    if k % 100 == 1 {
        m.push(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
            ..Default::default()
        }));
    }
    let track = heli_protocol::FlightMode::Track.custom_mode() as f32;
    let land = heli_protocol::FlightMode::Land.custom_mode() as f32;
    match k {
        100 => m.push(command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0],
        )),
        110 => m.push(command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, track, 0.0])),
        120 => m.push(setpoint(10.0, 30.0)),
        400 => m.push(param_set("REF_WN", 3.0)),
        600 => m.push(param_set("CTRL_TYPE", 1.0)),
        800 => m.push(setpoint(0.0, -20.0)),
        1200 => m.push(command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, land, 0.0])),
        _ => {}
    }
    m
}

/// The vehicle, its plant and the pure link core, with no sockets and no clock.
struct Rig {
    core: VehicleCore,
    plant: SimPlant,
    link: LinkCore,
    m: PlantMeasurement,
    base: Instant,
    /// Every datagram the vehicle sent, in order.
    sent: Vec<Vec<u8>>,
    /// Per tick: plant time, measured angles and the rotor command, as bits.
    trajectory: Vec<(u64, [u64; 3], Rotors)>,
    saves: usize,
    /// Ticks stepped as if nobody listened ([`Inputs::nobody_listening`]).
    mute: std::ops::Range<u64>,
    /// What each step returned to send.
    stepped: Vec<Vec<(crate::link::Destination, Outbound)>>,
}

impl Rig {
    fn new(seed: u64) -> Self {
        // The paper's plant with seeded sensor noise, so that the seed matters.
        let mut profile = heli_sim::Profile::builtin("paper").expect("built-in profile");
        profile.sensors.noise_std = [1e-3; 3];
        let nominal = heli_sim::Scenario::builtin("nominal").expect("built-in scenario");
        let mut plant =
            SimPlant::for_scenario(&profile, &nominal, &heli_sim::HeliParams::default(), seed)
                .expect("plant");
        let m = plant.measure();
        let store = ParamStore::new(profile_gains(&profile));
        let setup = Setup {
            notes: vec!["replayed".into()],
            ..Setup::bare(store, Persistence::File, EPOCH_US)
        };
        Self {
            core: VehicleCore::new(setup, &m).expect("core"),
            plant,
            link: LinkCore::new(&LinkConfig {
                // The core builds `.tlog` records only when a log is open; it never opens it.
                tlog: Some(std::path::PathBuf::from("replay.tlog")),
                ..LinkConfig::new(vec![Endpoint::UdpIn(SocketAddr::from((
                    [127, 0, 0, 1],
                    14560,
                )))])
            }),
            m,
            base: Instant::now(),
            sent: Vec::new(),
            trajectory: Vec::new(),
            saves: 0,
            mute: 0..0,
            stepped: Vec::new(),
        }
    }

    fn execute(&mut self, d: Decided, k: u64) {
        let us = EPOCH_US + k * TICK_US;
        for (dest, o) in &d.outbound {
            let planned = self.link.plan_send(dest.clone(), o, us);
            self.sent
                .extend(planned.datagrams.into_iter().map(|g| g.bytes));
        }
        for r in d.requests {
            match r {
                Request::SaveParams(_) => {
                    self.saves += 1;
                    let d = self.core.report(Report::Saved(Ok(())));
                    self.execute(d, k);
                }
                Request::SetSigning(_) => panic!("this flight sets no key"),
            }
        }
    }

    /// Frames arriving to be handled at tick `k`: decoded by the link; their `.tlog` records.
    fn receive(&mut self, frames: &[Vec<u8>], k: u64) -> (Vec<Inbound>, Vec<u8>) {
        let now = self.base + Duration::from_micros(k * TICK_US);
        let (mut inbound, mut tlog) = (Vec::new(), Vec::new());
        for f in frames {
            let r = self
                .link
                .on_datagram(0, gcs_addr(), f, now, EPOCH_US + k * TICK_US);
            inbound.extend(r.inbound);
            tlog.extend(r.tlog);
        }
        (inbound, tlog)
    }

    /// Tick `k` with these messages (already handled ones are not repeated).
    fn tick(&mut self, k: u64, inbound: &[Inbound]) {
        let forgotten = self.link.take_forgotten();
        let input = Inputs {
            inbound,
            measurement: self.m,
            link: self.link.stats(),
            plant: self.plant.faults(),
            forgotten: &forgotten,
            nobody_listening: self.mute.contains(&k),
            ..Default::default()
        };
        let out = self.core.step(&input, k as f64 * DT, DT);
        self.stepped.push(out.decided.outbound.clone());
        self.execute(out.decided, k);
        self.trajectory.push((
            self.m.t.to_bits(),
            self.m.angles.map(f64::to_bits),
            out.rotors,
        ));
        match out.rotors {
            Rotors::Thrust { front, back } => self.plant.step(front, back, DT),
            Rotors::Off => self.plant.step(0.0, 0.0, DT),
            Rotors::Hold => {}
        }
        self.m = self.plant.measure();
    }
}

/// The recorded flight: the rig after it and the `.tlog` of every inbound frame.
fn record() -> (Rig, Vec<u8>) {
    record_muted(0..0)
}

/// [`record`] with the ticks `mute` stepped as if nobody listened.
fn record_muted(mute: std::ops::Range<u64>) -> (Rig, Vec<u8>) {
    let mut rig = Rig::new(SEED);
    rig.mute = mute;
    let mut gcs = Encoder::new(255, 190);
    let mut seq = 0u8;
    let mut tlog = Vec::new();
    for k in 0..TICKS {
        rig.tick(k, &[]);
        // Between ticks k and k+1: the ground station's frames, handled as they arrive.
        let frames: Vec<Vec<u8>> = script(k + 1)
            .into_iter()
            .map(|m| {
                seq = seq.wrapping_add(1);
                gcs.encode(&Outbound::Message(m), seq, 0).expect("encodes")
            })
            .collect();
        let (inbound, records) = rig.receive(&frames, k + 1);
        tlog.extend(records);
        for i in &inbound {
            let d = rig.core.handle(i, (k + 1) as f64 * DT);
            rig.execute(d, k + 1);
        }
    }
    (rig, tlog)
}

/// `.tlog` records: 8-byte big-endian µs, then one unsigned MAVLink frame.
fn read_tlog(mut bytes: &[u8]) -> Vec<(u64, Vec<u8>)> {
    let mut out = Vec::new();
    while !bytes.is_empty() {
        assert!(bytes.len() > 10, "truncated record");
        let ts = u64::from_be_bytes(bytes[..8].try_into().expect("8 bytes"));
        let len = match bytes[8] {
            0xFD => 12 + usize::from(bytes[9]),
            0xFE => 8 + usize::from(bytes[9]),
            b => panic!("not a frame start: {b:#x}"),
        };
        out.push((ts, bytes[8..8 + len].to_vec()));
        bytes = &bytes[8 + len..];
    }
    out
}

/// A fresh vehicle fed the `.tlog`'s frames, each at the tick its stamp names.
fn replay(tlog: &[u8], seed: u64) -> Rig {
    let records = read_tlog(tlog);
    let mut rig = Rig::new(seed);
    let mut next = 0;
    for k in 0..TICKS {
        let mut frames = Vec::new();
        while let Some((ts, f)) = records.get(next)
            && (ts - EPOCH_US) / TICK_US == k
        {
            frames.push(f.clone());
            next += 1;
        }
        let (inbound, _) = rig.receive(&frames, k);
        rig.tick(k, &inbound);
    }
    assert_eq!(next, records.len(), "every record replayed");
    rig
}

#[test]
fn a_recorded_flight_replays_bit_for_bit() {
    let (flown, tlog) = record();
    // The flight did what the script asked: armed, tracked, switched, landed.
    assert!(
        flown
            .trajectory
            .iter()
            .any(|(_, a, _)| f64::from_bits(a[2]) > 0.4)
    );
    assert!(
        flown
            .trajectory
            .iter()
            .any(|(_, _, r)| matches!(r, Rotors::Thrust { .. }))
    );
    assert_eq!(
        flown.core.pilot().controller(),
        crate::control::registry::ControllerKind::T1
    );
    assert_eq!(flown.saves, 2, "one save per accepted PARAM_SET");
    assert!(
        read_tlog(&tlog).len() >= 20,
        "heartbeats and commands logged"
    );
    let replayed = replay(&tlog, SEED);
    assert_eq!(replayed.sent.len(), flown.sent.len());
    assert!(replayed.sent == flown.sent, "outbound frames differ");
    assert!(
        replayed.trajectory == flown.trajectory,
        "trajectory differs"
    );
    assert_eq!(
        replayed.core.protocol().mode(),
        flown.core.protocol().mode()
    );
    // Another seed's sensor noise is another flight: the comparison can fail.
    let other = replay(&tlog, SEED + 1);
    assert!(other.trajectory != flown.trajectory);
}

#[test]
fn a_flight_nobody_listens_to_flies_the_same_and_its_streams_resume_on_schedule() {
    let (flown, _) = record();
    // Muted from before arming to after the controller switch and the second set-point.
    let mute = 50..900;
    let (muted, _) = record_muted(mute.clone());
    assert!(muted.trajectory == flown.trajectory, "trajectory differs");
    let is_stream = |o: &Outbound| crate::mav::streams::STREAMS.contains(&o.message_id());
    let mut dropped = 0;
    for (k, (a, b)) in flown.stepped.iter().zip(&muted.stepped).enumerate() {
        if mute.contains(&(k as u64)) {
            // Only the telemetry streams are left out; STATUSTEXT, ACKs... are not.
            let kept: Vec<_> = a.iter().filter(|(_, o)| !is_stream(o)).cloned().collect();
            assert_eq!(b, &kept, "tick {k}");
            dropped += a.len() - kept.len();
        } else {
            assert_eq!(a, b, "tick {k}");
        }
    }
    assert!(
        dropped > 1000,
        "the muted ticks had streams to leave out: {dropped}"
    );
    assert!(
        flown.stepped[mute.end as usize..]
            .iter()
            .flatten()
            .any(|(_, o)| o.message_id() == crate::mav::streams::id::DEBUG_FLOAT_ARRAY),
        "the weights stream resumes"
    );
}
