#!/usr/bin/env python3
"""PARAM_SET flood: how many PARAM_SETs per second the vehicle answers (docs/reliability.md).

    tests/.venv/bin/python scripts/param-set-flood.py --bin target/release/heli-vehicle \
        --rate 5000 --seconds 2 [--params /tmp/p.toml]

Starts the vehicle on a free loopback port, sends PARAM_SET(REF_WN) at --rate for --seconds
(values cycling so every set is a change), then counts the PARAM_VALUE replies for 3 s more,
and reports the vehicle's own account of the loss: SYS_STATUS errors_comm (corrupt frames plus
datagrams the kernel dropped because the vehicle's receive buffer was full) before and after.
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
from proc_util import free_udp_port, stop  # noqa: E402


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
    a = ap.parse_args()
    port = free_udp_port()
    args = [a.bin, "run", "--link", f"udpin:127.0.0.1:{port}"]
    if a.params:
        args += ["--params", a.params]
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        c = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                       source_component=190)
        c.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        for _ in range(50):
            c.mav.heartbeat_send(6, 8, 0, 0, 0)
            if c.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2):
                break
        before = errors_comm(c)
        n = int(a.rate * a.seconds)
        t0 = time.monotonic()
        for i in range(n):
            while time.monotonic() < t0 + i / a.rate:
                pass
            c.mav.param_set_send(1, 1, b"REF_WN", 2.0 + (i % 100) * 0.01, 9)
        dt = time.monotonic() - t0
        got, end, after, beat = 0, time.monotonic() + 3, None, 0.0
        for _ in range(10_000_000):
            if time.monotonic() >= end:
                break
            # The kernel's drop counter reaches the vehicle with the next datagram that gets
            # through: a ground station's heartbeat brings it (as a real one does at 1 Hz).
            if time.monotonic() >= beat:
                c.mav.heartbeat_send(6, 8, 0, 0, 0)
                beat = time.monotonic() + 0.5
            m = c.recv_match(type=["PARAM_VALUE", "SYS_STATUS"], blocking=True, timeout=0.2)
            if m is None:
                continue
            if m.get_type() == "PARAM_VALUE":
                got += 1
            else:
                after = m.errors_comm
        dropped = "unknown" if after is None or before is None else after - before
        print(f"sent {n} PARAM_SET in {dt:.2f} s ({n / dt:.0f}/s); "
              f"PARAM_VALUE received {got} ({100 * got / n:.1f} %); "
              f"vehicle reports {dropped} dropped (SYS_STATUS errors_comm)")
    finally:
        stop(p)


if __name__ == "__main__":
    main()
