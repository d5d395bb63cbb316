#!/usr/bin/env python3
"""Baseline for the vehicle's MAVLink bench (docs/performance.md, "Vehicle I/O and pacing").

Times pymavlink on the same bytes as `cargo bench -p heli-vehicle --bench mavlink` (which writes
them to target/mavlink-bench-frames.txt): `parse_buffer` of each frame as its own datagram into
a fresh MAVLink object (as the Rust bench uses a fresh LinkCore per pass), unsigned and signed
with the same key; and `pack` of the vehicle's ATTITUDE + HEARTBEAT, unsigned and signed.
Prints the median ns per frame of each; with --rust NAME=NS ... also the ratio.

Run: tests/.venv/bin/python scripts/bench-pymavlink.py [--reps 3000]
"""

import argparse
import pathlib
import statistics
import sys
import time

from pymavlink.dialects.v20 import ardupilotmega as mav2

KEY = bytes([0x42] * 32)
FRAMES = pathlib.Path(__file__).resolve().parent.parent / "target" / "mavlink-bench-frames.txt"


def new_mav(signed):
    m = mav2.MAVLink(None, srcSystem=1, srcComponent=1)
    m.robust_parsing = True
    if signed:
        m.signing.secret_key = KEY
        m.signing.link_id = 0
        m.signing.sign_outgoing = True
        m.signing.timestamp = 1
    return m


def median_ns_per_frame(run, reps, frames_per_rep):
    samples = []
    for _ in range(reps):
        samples.append(run() / frames_per_rep)
    return statistics.median(samples)


def bench_receive(frames, signed, reps):
    def run():
        m = new_mav(signed)
        t0 = time.perf_counter_ns()
        got = 0
        for f in frames:
            got += len(m.parse_buffer(f) or [])
        dt = time.perf_counter_ns() - t0
        if got != len(frames):
            sys.exit(f"pymavlink parsed {got} of {len(frames)} frames (signed={signed})")
        if signed and m.signing.goodsig_count != len(frames):
            sys.exit(f"pymavlink verified {m.signing.goodsig_count} of {len(frames)} signatures")
        return dt

    return median_ns_per_frame(run, reps, len(frames))


def bench_send(signed, reps):
    m = new_mav(signed)
    att = m.attitude_encode(123456, 0.0, 0.1234, -0.5678, 0.0, 0.0123, -0.0456)
    hb = m.heartbeat_encode(
        mav2.MAV_TYPE_HELICOPTER,
        mav2.MAV_AUTOPILOT_GENERIC,
        mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav2.MAV_MODE_FLAG_SAFETY_ARMED,
        2,
        mav2.MAV_STATE_ACTIVE,
        3,
    )

    def run():
        t0 = time.perf_counter_ns()
        n = len(att.pack(m)) + len(hb.pack(m))
        dt = time.perf_counter_ns() - t0
        assert n > 0
        return dt

    return median_ns_per_frame(run, reps, 2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3000)
    ap.add_argument("--rust", nargs="*", default=[], help="NAME=NS_PER_FRAME from the Rust bench")
    args = ap.parse_args()
    if not FRAMES.exists():
        sys.exit(f"{FRAMES} missing: run `cargo bench -p heli-vehicle --bench mavlink` first")
    sets = {"in-unsigned": [], "in-signed": []}
    for line in FRAMES.read_text().splitlines():
        tag, hexbytes = line.split()
        sets[tag].append(bytes.fromhex(hexbytes))
    results = {
        "receive_unsigned": bench_receive(sets["in-unsigned"], False, args.reps),
        "receive_signed": bench_receive(sets["in-signed"], True, args.reps),
        "send_unsigned": bench_send(False, args.reps),
        "send_signed": bench_send(True, args.reps),
    }
    rust = dict(kv.split("=") for kv in args.rust)
    for name, ns in results.items():
        line = f"pymavlink {name:17s} {ns:9.0f} ns/frame"
        if name in rust:
            r = float(rust[name])
            line += f"   heli {r:7.0f} ns/frame   ratio {ns / r:6.1f}x"
        print(line)


if __name__ == "__main__":
    main()
