//! Speed of the vehicle's MAVLink path (docs/performance.md, "Vehicle I/O and pacing"): a
//! fixed set of real frames (ATTITUDE, HEARTBEAT, COMMAND_LONG, SET_ATTITUDE_TARGET,
//! PARAM_SET, unsigned and signed) through the link's own receive path
//! (`LinkCore::receive_into` with one reused `Admitted`, as the driver calls it: framing,
//! signing rule, peer table, addressing, decode), and the outbound telemetry (ATTITUDE,
//! HEARTBEAT) through `LinkCore::plan_send_into` with one reused `PlanBuf` (encode, sign), as
//! the driver sends — no sockets, so this is the CPU cost per frame. The `_logging` variants
//! have a `.tlog` open, so the core also builds the records; `signature_only` is the SHA-256
//! floor of a signed send.
//!
//! The same bytes are written to `target/mavlink-bench-frames.txt` (hex, one frame a line) so
//! `scripts/bench-pymavlink.py` times pymavlink's `parse_buffer` / `pack` on exactly them.
//! Run both side by side:
//! `cargo bench -p heli-vehicle --bench mavlink -- --warm-up-time 1 --measurement-time 3`
//! then `tests/.venv/bin/python scripts/bench-pymavlink.py`.

use std::fmt::Write as _;
use std::hint::black_box;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use heli_protocol::dialect::{
    ATTITUDE_DATA, AttitudeTargetTypemask, COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd,
    MavMessage, MavModeFlag, MavParamType, MavState, MavType, PARAM_SET_DATA,
    SET_ATTITUDE_TARGET_DATA,
};
use heli_protocol::{Encoder, Outbound, SigningKey};
use heli_vehicle::link::core::{Admitted, LinkCore, PlanBuf};
use heli_vehicle::link::{Destination, Endpoint, LinkConfig};

/// Wall clock handed to the link (µs since the Unix epoch); signed frames are stamped near it.
const UNIX_US: u64 = 1_750_000_000_000_000;
/// The signing key of the signed half (the same 32 bytes in the Python script).
const KEY: [u8; 32] = [0x42; 32];

fn gcs() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 14550))
}

fn config(signing: Option<SigningKey>) -> LinkConfig {
    let mut cfg = LinkConfig::new(vec![Endpoint::UdpOut(gcs())]);
    cfg.signing = signing;
    cfg
}

/// The ground station's frames: what a GCS sends a flying vehicle.
fn inbound_messages() -> Vec<MavMessage> {
    vec![
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
            ..Default::default()
        }),
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 123_456,
            roll: 0.01,
            pitch: 0.12,
            yaw: -0.7,
            rollspeed: 0.001,
            pitchspeed: 0.02,
            yawspeed: -0.03,
        }),
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            param1: 30.0,
            param2: 10_000.0,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
        MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
            time_boot_ms: 123_456,
            q: [0.995, 0.0, 0.0998, 0.0],
            type_mask: AttitudeTargetTypemask::from_bits_truncate(0x07),
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 2.5,
            param_id: heli_protocol::param_id::encode_param_id("ENV_ELEV_MAX").expect("valid id"),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            target_system: 1,
            target_component: 1,
        }),
    ]
}

/// The frames as bytes: unsigned, then signed (timestamps strictly increasing per stream).
fn frames(signed: bool) -> Vec<Vec<u8>> {
    let mut enc = Encoder::new(255, 190);
    if signed {
        enc.set_signing(Some(SigningKey::from_bytes(KEY)), 0);
    }
    inbound_messages()
        .into_iter()
        .enumerate()
        .map(|(i, m)| {
            let i = i as u64;
            enc.encode(&Outbound::Message(m), i as u8, UNIX_US + i * 10)
                .expect("bench frame encodes")
        })
        .collect()
}

/// The vehicle's 10 Hz/20 Hz telemetry: what it encodes most.
fn outbound_messages() -> Vec<Outbound> {
    vec![
        Outbound::Message(MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 123_456,
            roll: 0.0,
            pitch: 0.1234,
            yaw: -0.5678,
            rollspeed: 0.0,
            pitchspeed: 0.0123,
            yawspeed: -0.0456,
        })),
        Outbound::Message(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 2,
            mavtype: MavType::MAV_TYPE_HELICOPTER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })),
    ]
}

/// A config with a `.tlog` open (the core builds the records; the bench writes no file).
fn logging(mut cfg: LinkConfig) -> LinkConfig {
    cfg.tlog = Some(PathBuf::from("bench.tlog"));
    cfg
}

/// Feed every frame to a fresh core and return how many became messages, reusing one
/// `Admitted` as the link's driver does.
fn receive_all(core: &mut LinkCore, frames: &[Vec<u8>], now: Instant) -> usize {
    let mut r = Admitted::default();
    frames
        .iter()
        .map(|f| {
            core.receive_into(0, gcs(), black_box(f), now, UNIX_US + 1_000, &mut r);
            let n = r.inbound.len();
            r.clear();
            n
        })
        .sum()
}

fn write_frames(unsigned: &[Vec<u8>], signed: &[Vec<u8>]) {
    let mut text = String::new();
    for (tag, set) in [("in-unsigned", unsigned), ("in-signed", signed)] {
        for f in set {
            let hex: String = f.iter().fold(String::new(), |mut s, b| {
                let _ = write!(s, "{b:02x}");
                s
            });
            let _ = writeln!(text, "{tag} {hex}");
        }
    }
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/mavlink-bench-frames.txt");
    if let Err(e) = std::fs::write(&path, text) {
        eprintln!("could not write {}: {e}", path.display());
    }
}

fn bench(c: &mut Criterion) {
    let unsigned = frames(false);
    let signed = frames(true);
    write_frames(&unsigned, &signed);
    let key = Some(SigningKey::from_bytes(KEY));
    let now = Instant::now();
    // Every frame must make it through, or the bench would time the drop path.
    for (set, k) in [(&unsigned, None), (&signed, key.clone())] {
        let mut core = LinkCore::new(&config(k));
        assert_eq!(
            receive_all(&mut core, set, now),
            set.len(),
            "{:?}",
            core.stats()
        );
    }

    let mut g = c.benchmark_group("mavlink");
    g.throughput(Throughput::Elements(unsigned.len() as u64));
    g.bench_function("receive_unsigned_5_frames", |b| {
        b.iter_batched_ref(
            || LinkCore::new(&config(None)),
            |core| receive_all(core, &unsigned, now),
            BatchSize::SmallInput,
        );
    });
    // The same with a `.tlog` open: one record built per frame.
    g.bench_function("receive_unsigned_5_frames_logging", |b| {
        b.iter_batched_ref(
            || LinkCore::new(&logging(config(None))),
            |core| receive_all(core, &unsigned, now),
            BatchSize::SmallInput,
        );
    });
    // Framing + CRC + decode alone, to see what the rest of the receive pipeline costs.
    g.bench_function("parse_datagram_unsigned_5_frames", |b| {
        b.iter(|| {
            unsigned
                .iter()
                .map(|f| heli_protocol::parse_datagram(black_box(f)).len())
                .sum::<usize>()
        });
    });
    g.throughput(Throughput::Elements(signed.len() as u64));
    g.bench_function("receive_signed_5_frames", |b| {
        // A fresh core per pass: the same signed frames again would be replays.
        b.iter_batched_ref(
            || LinkCore::new(&config(key.clone())),
            |core| receive_all(core, &signed, now),
            BatchSize::SmallInput,
        );
    });
    g.bench_function("receive_signed_5_frames_logging", |b| {
        b.iter_batched_ref(
            || LinkCore::new(&logging(config(key.clone()))),
            |core| receive_all(core, &signed, now),
            BatchSize::SmallInput,
        );
    });

    let out = outbound_messages();
    g.throughput(Throughput::Elements(out.len() as u64));
    for (name, cfg) in [
        ("send_unsigned_2_frames", config(None)),
        ("send_signed_2_frames", config(key.clone())),
        ("send_unsigned_2_frames_logging", logging(config(None))),
        ("send_signed_2_frames_logging", logging(config(key.clone()))),
    ] {
        let mut core = LinkCore::new(&cfg);
        let mut t = UNIX_US;
        // One reused plan, as the link's driver sends.
        let mut plan = PlanBuf::default();
        g.bench_function(name, |b| {
            b.iter(|| {
                t += 10;
                out.iter()
                    .map(|o| {
                        core.plan_send_into(Destination::All, black_box(o), t, &mut plan);
                        plan.datagrams().len() + plan.tlog().map_or(0, <[u8]>::len)
                    })
                    .sum::<usize>()
            });
        });
    }
    // The floor of a signed send: the signature alone (SHA-256 of key and frame), on the
    // frames the signed send produces.
    let signed_out: Vec<Vec<u8>> = {
        let mut core = LinkCore::new(&config(Some(SigningKey::from_bytes(KEY))));
        out.iter()
            .flat_map(|o| core.plan_send(Destination::All, o, UNIX_US).datagrams)
            .map(|d| d.bytes)
            .collect()
    };
    let signer = SigningKey::from_bytes(KEY);
    g.bench_function("signature_only_2_frames", |b| {
        b.iter(|| {
            signed_out
                .iter()
                .filter_map(|f| signer.signature_of(black_box(f)))
                .count()
        });
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
