#!/usr/bin/env python3
"""PARAM_SET flood: how many PARAM_SETs per second the vehicle answers (docs/reliability.md).

    tests/.venv/bin/python scripts/param-set-flood.py --bin target/release/heli-vehicle \
        --rate 5000 --seconds 2 [--params /tmp/p.toml]

Starts the vehicle on a free loopback port, sends PARAM_SET(REF_WN) at --rate for --seconds
(values cycling so every set is a change), then counts the PARAM_VALUE replies for 3 s more,
and reports the vehicle's own account of the loss: SYS_STATUS errors_comm (corrupt frames plus
datagrams the kernel dropped because the vehicle's receive buffer was full) before and after.
Then the kernel's account from /proc/net/udp: drops at the vehicle's socket (must equal what
the vehicle reports), drops at this client's socket (replies the vehicle sent that this
client's own full receive buffer lost: --rcvbuf), and what is left unread at the vehicle.
Every loop is bounded."""

import argparse
import os
import pathlib
import socket
import subprocess
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "tests"))
from proc_util import free_udp_port, stop, udp_socket  # noqa: E402


# ATTITUDE, ATTITUDE_TARGET, ACTUATOR_OUTPUT_STATUS, DEBUG_FLOAT_ARRAY, NAMED_VALUE_FLOAT,
# SYSTEM_TIME, MISSION_CURRENT, CURRENT_MODE.
STREAMS_OFF = [30, 83, 375, 350, 251, 2, 42, 436]


def errors_comm(c):
    """SYS_STATUS errors_comm, waiting at most 3 s for one (None if none came)."""
    end = time.monotonic() + 3
    for _ in range(1000):
        if time.monotonic() >= end:
            return None
        m = c.recv_match(type="SYS_STATUS", blocking=True, timeout=0.2)
        if m is not None:
            return m.errors_comm
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/heli-vehicle")
    ap.add_argument("--rate", type=float, default=1000)
    ap.add_argument("--seconds", type=float, default=2)
    ap.add_argument("--params", default=None)
    ap.add_argument("--rcvbuf", type=int, default=8 << 20,
                    help="this client's SO_RCVBUF request (the kernel caps it at rmem_max)")
    a = ap.parse_args()
    port = free_udp_port()
    args = [a.bin, "run", "--link", f"udpin:127.0.0.1:{port}"]
    if a.params:
        args += ["--params", a.params]
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        c = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                       source_component=190)
        c.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, a.rcvbuf)
        for _ in range(50):
            c.mav.heartbeat_send(6, 8, 0, 0, 0)
            if c.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2):
                break
        # This client's streams off (per-GCS intervals) but SYS_STATUS and the fixed 1 Hz
        # HEARTBEAT: what the kernel drops at this socket is then PARAM_VALUEs but a few.
        for mid in STREAMS_OFF:
            c.mav.command_long_send(1, 1, 511, 0, mid, -1, 0, 0, 0, 0, 0)
            ack = c.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
            if ack is None or ack.result != 0:
                sys.exit(f"SET_MESSAGE_INTERVAL({mid}, off): {ack}")
        before = errors_comm(c)
        me = c.port.getsockname()[1]
        k0_vehicle, k0_me = udp_socket(port), udp_socket(me)
        n = int(a.rate * a.seconds)
        t0 = time.monotonic()
        for i in range(n):
            while time.monotonic() < t0 + i / a.rate:
                pass
            c.mav.param_set_send(1, 1, b"REF_WN", 2.0 + (i % 100) * 0.01, 9)
        dt = time.monotonic() - t0
        got, end, after, beat, beats = 0, time.monotonic() + 3, None, 0.0, 0
        for _ in range(10_000_000):
            if time.monotonic() >= end:
                break
            # The kernel's drop counter reaches the vehicle with the next datagram that gets
            # through: a ground station's heartbeat brings it (as a real one does at 1 Hz).
            if time.monotonic() >= beat:
                c.mav.heartbeat_send(6, 8, 0, 0, 0)
                beat, beats = time.monotonic() + 0.5, beats + 1
            m = c.recv_match(type=["PARAM_VALUE", "SYS_STATUS"], blocking=True, timeout=0.2)
            if m is None:
                continue
            if m.get_type() == "PARAM_VALUE":
                got += 1
            else:
                after = m.errors_comm
        k1_vehicle, k1_me = udp_socket(port), udp_socket(me)
        dropped = "unknown" if after is None or before is None else after - before
        print(f"sent {n} PARAM_SET in {dt:.2f} s ({n / dt:.0f}/s); "
              f"PARAM_VALUE received {got} ({100 * got / n:.1f} %); "
              f"vehicle reports {dropped} dropped (SYS_STATUS errors_comm)")
        # The kernel's own figures: what it dropped at the vehicle's socket (should equal what
        # the vehicle reports) and at ours (replies lost at this client: the vehicle answered
        # them), and what is still queued, unread, at the vehicle.
        if k0_vehicle and k1_vehicle and k0_me and k1_me:
            kv, km = k1_vehicle[1] - k0_vehicle[1], k1_me[1] - k0_me[1]
            print(f"kernel: dropped at the vehicle's socket {kv}, at this client's {km}; "
                  f"queued unread at the vehicle {k1_vehicle[0]} bytes; "
                  f"unaccounted {n - got - kv - km} (every set is accounted for when this is "
                  f"in [-{beats}, 0]: the kernel's drops may include our {beats} heartbeats)")
    finally:
        stop(p)


if __name__ == "__main__":
    main()
