//! The vehicle's inbound path without sockets: the real [`LinkCore`] and the vehicle core
//! ([`VehicleCore`]: state machine, pilot, health) with the vehicle clock advanced by the
//! input itself, as `heli-vehicle run` wires them. The plant is held at rest (its
//! measurement does not follow the rotor commands): the path under test is the inbound one.
//!
//! Input formats (records until the bytes run out):
//! - [`datagram`]: `[ctl][len: u16 LE][len bytes]`: one UDP datagram from peer `ctl & 3`;
//!   `ctl & 0x80` ticks the control loop once before it, `ctl & 0x40` lets 2 s of vehicle
//!   time pass first (protocol timeouts and retries, the GCS-loss failsafe).
//! - [`params_protocol`] / [`mission_protocol`]: `[ctl][selector][sysid][compid][len][len
//!   bytes]`: the message `selector` picks from the protocol's set, parsed from the bytes as
//!   a MAVLink 2 payload (short payloads are zero-extended, as on the wire), delivered as if
//!   from peer `ctl & 3`, signed if `ctl & 0x20`; ticks as above.
//!
//! Invariants checked after every step: nothing the vehicle sends fails to encode; every
//! parameter is finite and inside its table range; the commanded target is finite.

// The legacy mission and mode messages are part of what ground stations send.
#![allow(deprecated)]

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use heli_protocol::dialect::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, HEARTBEAT_DATA, MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA,
    MISSION_COUNT_DATA, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_DATA,
    MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA, MISSION_SET_CURRENT_DATA,
    PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA, SET_MODE_DATA,
};
use heli_protocol::mavlink::{MavlinkVersion, Message, MessageData};
use heli_protocol::{MavHeader, MavMessage, Outbound};
use heli_vehicle::link::core::LinkCore;
use heli_vehicle::link::{Destination, Endpoint, Inbound, InboundMessage, LinkConfig, PeerId};
use heli_vehicle::mav::{Persistence, ProtocolMachine};
use heli_vehicle::onboard::{Decided, Inputs, Report, Request, Setup, VehicleCore};
use heli_vehicle::params::ParamStore;
use heli_vehicle::plant::PlantMeasurement;
use heli_vehicle::run::setup::profile_gains;

use crate::input::Bytes;

/// Control period of the rig, s (the vehicle's default 100 Hz).
const DT: f64 = 0.01;
/// Wall-clock time at vehicle time 0, µs (fixed: runs are reproducible).
const EPOCH_US: u64 = 1_800_000_000_000_000;
/// Records read at most per input (bounds one execution's time).
const MAX_RECORDS: usize = 512;
/// Long waits (2 s of vehicle time each) per input at most, for the same reason.
const MAX_LONG_WAITS: u32 = 8;

/// Message ids of the parameter protocol (plus what touches parameters: PREFLIGHT_STORAGE in
/// COMMAND_LONG, HEARTBEAT for liveness).
pub const PARAM_MESSAGES: [u32; 6] = [
    PARAM_REQUEST_READ_DATA::ID,
    PARAM_REQUEST_LIST_DATA::ID,
    PARAM_SET_DATA::ID,
    COMMAND_LONG_DATA::ID,
    COMMAND_INT_DATA::ID,
    HEARTBEAT_DATA::ID,
];
/// Message ids of the mission protocol (plus commands and modes that start, pause and jump in
/// missions).
pub const MISSION_MESSAGES: [u32; 13] = [
    MISSION_COUNT_DATA::ID,
    MISSION_ITEM_INT_DATA::ID,
    MISSION_ITEM_DATA::ID,
    MISSION_REQUEST_LIST_DATA::ID,
    MISSION_REQUEST_INT_DATA::ID,
    MISSION_REQUEST_DATA::ID,
    MISSION_ACK_DATA::ID,
    MISSION_CLEAR_ALL_DATA::ID,
    MISSION_SET_CURRENT_DATA::ID,
    COMMAND_LONG_DATA::ID,
    COMMAND_INT_DATA::ID,
    SET_MODE_DATA::ID,
    HEARTBEAT_DATA::ID,
];

/// The link core and the vehicle core, wired as the control loop wires them.
#[derive(Debug)]
pub struct Rig {
    core: LinkCore,
    vehicle: VehicleCore,
    now: f64,
    start: Instant,
    peers: [Option<PeerId>; 4],
    long_waits: u32,
}

impl Default for Rig {
    fn default() -> Self {
        Rig::new()
    }
}

impl Rig {
    /// A vehicle (system 1/1, `paper` profile defaults) with one udpin endpoint.
    pub fn new() -> Rig {
        let cfg = LinkConfig::new(vec![Endpoint::UdpIn(SocketAddr::from((
            [127, 0, 0, 1],
            14560,
        )))]);
        let profile = heli_sim::Profile::builtin("paper").expect("the paper profile is built in");
        let store = ParamStore::new(profile_gains(&profile));
        let setup = Setup::bare(store, Persistence::File, EPOCH_US);
        Rig {
            core: LinkCore::new(&cfg),
            vehicle: VehicleCore::new(setup, &PlantMeasurement::default())
                .expect("the paper profile's gains build"),
            now: 0.0,
            start: Instant::now(),
            peers: [None; 4],
            long_waits: 0,
        }
    }

    fn unix_us(&self) -> u64 {
        EPOCH_US + (self.now * 1e6) as u64
    }

    fn instant(&self) -> Instant {
        self.start + Duration::from_secs_f64(self.now)
    }

    fn addr(peer: u8) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], 20_000 + u16::from(peer & 3)))
    }

    /// Apply the tick bits of a record's control byte.
    fn time_passes(&mut self, ctl: u8) {
        if ctl & 0x40 != 0 && self.long_waits < MAX_LONG_WAITS {
            self.long_waits += 1;
            for _ in 0..(2.0 / DT) as usize {
                self.tick();
            }
        } else if ctl & 0x80 != 0 {
            self.tick();
        }
    }

    /// One control period, the plant at rest.
    pub fn tick(&mut self) {
        self.now += DT;
        let forgotten = self.core.take_forgotten();
        let input = Inputs {
            measurement: PlantMeasurement {
                t: self.now,
                angles: [0.0; 3],
                rates: Some([0.0; 3]),
            },
            link: self.core.stats(),
            forgotten: &forgotten,
            ..Default::default()
        };
        let out = self.vehicle.step(&input, self.now, DT);
        self.send(out.decided);
    }

    /// One datagram from peer `peer` (0–3).
    pub fn datagram(&mut self, peer: u8, bytes: &[u8]) {
        let r = self
            .core
            .on_datagram(0, Self::addr(peer), bytes, self.instant(), self.unix_us());
        for i in &r.inbound {
            self.peers[usize::from(peer & 3)] = Some(i.peer);
            self.deliver(i);
        }
    }

    /// A message delivered as the link would deliver it.
    pub fn deliver(&mut self, inbound: &Inbound) {
        let out = self.vehicle.handle(inbound, self.now);
        self.send(out);
    }

    /// The peer id of `peer`, introducing it to the link with a heartbeat if it is new.
    fn peer(&mut self, peer: u8) -> Option<PeerId> {
        let i = usize::from(peer & 3);
        if self.peers[i].is_none() {
            let hb = heli_protocol::Encoder::new(255, 190 + (peer & 3))
                .encode(
                    &Outbound::Message(MavMessage::HEARTBEAT(Default::default())),
                    0,
                    self.unix_us(),
                )
                .ok()?;
            self.datagram(peer, &hb);
        }
        self.peers[i]
    }

    fn send(&mut self, d: Decided) {
        self.plan(d.outbound);
        for r in d.requests {
            match r {
                Request::SetSigning(key) => self.core.set_signing(key),
                Request::SaveParams(_) => {
                    let released = self.vehicle.report(Report::Saved(Ok(())));
                    self.plan(released.outbound);
                }
            }
        }
        self.check();
    }

    fn plan(&mut self, out: Vec<(Destination, Outbound)>) {
        for (dest, o) in out {
            self.core.plan_send(dest, &o, self.unix_us());
        }
    }

    /// The invariants (module docs).
    pub fn check(&self) {
        assert_eq!(
            self.core.stats().encode_errors,
            0,
            "the vehicle produced a message it cannot encode"
        );
        params_in_range(self.vehicle().params());
        let (e, t) = self.vehicle().target();
        assert!(
            e.is_finite() && t.is_finite(),
            "target ({e}, {t}) not finite"
        );
    }

    /// The state machine, for assertions of tests.
    pub fn vehicle(&self) -> &ProtocolMachine {
        self.vehicle.protocol()
    }
}

/// Every parameter of `p` finite and inside its table range.
pub fn params_in_range(p: &ParamStore) {
    for i in 0..p.len() {
        let (Some(def), Some(v)) = (p.def(i), p.value(i)) else {
            panic!(
                "parameter index {i} of {} has no definition or value",
                p.len()
            );
        };
        assert!(
            v.is_finite() && v >= def.min && v <= def.max,
            "{} = {v} outside [{}, {}]",
            def.name,
            def.min,
            def.max
        );
    }
}

/// Raw datagrams through the link and the state machine (module docs for the format).
pub fn datagram(data: &[u8]) {
    let mut rig = Rig::new();
    let mut b = Bytes::new(data);
    for _ in 0..MAX_RECORDS {
        let Some(ctl) = b.u8() else { break };
        let len = b.u16().unwrap_or(0);
        let bytes = b.take(usize::from(len));
        rig.time_passes(ctl);
        rig.datagram(ctl, bytes);
    }
    rig.tick();
}

fn structured(data: &[u8], set: &[u32]) {
    let mut rig = Rig::new();
    let mut b = Bytes::new(data);
    for seq in 0..MAX_RECORDS {
        let (Some(ctl), Some(sel), Some(sys), Some(comp), Some(len)) =
            (b.u8(), b.u8(), b.u8(), b.u8(), b.u8())
        else {
            break;
        };
        let payload = b.take(usize::from(len));
        rig.time_passes(ctl);
        let msg_id = set[usize::from(sel) % set.len()];
        // Invalid enum values are the link's business (the datagram target covers them):
        // here the message is well formed and only its values are the fuzzer's.
        let Ok(msg) = MavMessage::parse(MavlinkVersion::V2, msg_id, payload) else {
            continue;
        };
        let Some(peer) = rig.peer(ctl) else { continue };
        // Addressing is the link's filter too; keep what the link would deliver.
        if !heli_vehicle::link::core::addressed_to(
            msg.target_system_id(),
            msg.target_component_id(),
            1,
            1,
        ) {
            continue;
        }
        rig.deliver(&Inbound {
            peer,
            header: MavHeader {
                system_id: u32::from(sys),
                component_id: comp,
                sequence: seq as u8,
            },
            message: InboundMessage::Known(msg),
            signed: ctl & 0x20 != 0,
        });
    }
    rig.tick();
}

/// Parameter-protocol messages with any field values (module docs for the format).
pub fn params_protocol(data: &[u8]) {
    structured(data, &PARAM_MESSAGES);
}

/// Mission-protocol messages with any field values (module docs for the format).
pub fn mission_protocol(data: &[u8]) {
    structured(data, &MISSION_MESSAGES);
}
