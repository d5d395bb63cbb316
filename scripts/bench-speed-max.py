#!/usr/bin/env python3
"""Closed loop at `--speed max`, armed and flying (docs/performance.md, "Vehicle I/O and pacing").

Starts the release vehicle (`target/release/heli-vehicle run --speed max`, udpin on a loopback
port), connects a pymavlink ground station, sets FS_GCS_TIMEOUT to its maximum and
FS_GCS_ACTION 0 (a wall-clock heartbeat every 0.1 s is thousands of simulated seconds apart at
this speed), SR_ATTITUDE 100 Hz, arms, enters TRACK with a set-point (10° elevation, 30° travel),
then measures simulated seconds per wall second from ATTITUDE `time_boot_ms`:

1. "client": the ground station reads every ATTITUDE it can for --seconds of wall time;
2. "no client": the ground station closes its socket for --silence and then 2 × --silence wall
   seconds, each time a new socket reads one ATTITUDE after; the vehicle keeps sending to the
   departed peer for its 10 s peer timeout in both, so the difference of the two is the rate
   with no peer at all.

Run: cargo build --release --bins && tests/.venv/bin/python scripts/bench-speed-max.py
"""

import argparse
import math
import os
import pathlib
import subprocess
import sys
import time

from pymavlink import mavutil

mav = mavutil.mavlink
ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from proc_util import stop  # noqa: E402
TRACK = 2


def connect(port):
    c = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                   source_component=190, dialect="ardupilotmega")
    return c


def hb(c):
    c.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def greet(c):
    """Send our heartbeat on `c` and wait for the vehicle's (system 1); exit the script if
    none comes within 10 s. Returns `c`."""
    hb(c)
    if wait(c, "HEARTBEAT", 10.0, lambda m: m.get_srcSystem() == 1) is None:
        sys.exit("no vehicle heartbeat")
    return c


def wait(c, typ, timeout, cond=None, max_datagrams=5_000_000):
    """The first `typ` message (matching `cond`) within `timeout`. At --speed max the vehicle
    sends far more telemetry than pymavlink can parse, so datagrams of other types are skipped
    by their message id before parsing (setup only; the measurement uses recv_match)."""
    msgid = getattr(mav, f"MAVLINK_MSG_ID_{typ}")
    deadline = time.monotonic() + timeout
    c.port.settimeout(0.2)
    for _ in range(max_datagrams):
        if time.monotonic() > deadline:
            return None
        try:
            data = c.port.recv(65535)
        except OSError:
            hb(c)
            continue
        if len(data) < 10 or data[0] != 0xFD or int.from_bytes(data[7:10], "little") != msgid:
            continue
        for m in c.mav.parse_buffer(data) or []:
            if m.get_type() == typ and (cond is None or cond(m)):
                return m
    return None


def command(c, cmd, *p, tries=20):
    p = list(p) + [0.0] * (7 - len(p))
    ack = None
    for _ in range(tries):
        hb(c)
        c.mav.command_long_send(1, 1, cmd, 0, *p)
        ack = wait(c, "COMMAND_ACK", 2.0, lambda m: m.command == cmd)
        if ack is not None and ack.result != mav.MAV_RESULT_TEMPORARILY_REJECTED:
            return ack
        time.sleep(0.1)
    return ack


def param_set(c, name, value):
    for _ in range(10):
        c.mav.param_set_send(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32)
        m = wait(c, "PARAM_VALUE", 2.0, lambda m: m.param_id == name)
        if m is not None and abs(m.param_value - value) < 1e-3:
            return
    sys.exit(f"PARAM_SET {name}={value} not confirmed")


def setpoint(c):
    r, y = math.radians(10.0) / 2, math.radians(30.0) / 2
    q = [math.cos(r) * math.cos(y), math.sin(r) * math.cos(y), math.sin(r) * math.sin(y),
         math.cos(r) * math.sin(y)]
    c.mav.set_attitude_target_send(0, 1, 1, 1 | 2 | 4 | 64, q, 0, 0, 0, 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="wall seconds per measurement")
    ap.add_argument("--silence", type=float, default=15.0,
                    help="wall seconds of the shorter no-client silence (> the 10 s peer timeout)")
    ap.add_argument("--port", type=int, default=14790)
    args = ap.parse_args()
    exe = os.environ.get("HELI_VEHICLE_BIN", str(ROOT / "target/release/heli-vehicle"))
    proc = subprocess.Popen([exe, "run", "--link", f"udpin:127.0.0.1:{args.port}", "--speed",
                             "max", "--log-level", "warn"], stdout=subprocess.DEVNULL)
    try:
        c = greet(connect(args.port))
        param_set(c, "FS_GCS_TIMEOUT", 600.0)
        param_set(c, "FS_GCS_ACTION", 0.0)
        ack = command(c, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
            sys.exit(f"arm: {ack}")
        setpoint(c)
        ack = command(c, mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, TRACK)
        if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
            sys.exit(f"TRACK: {ack}")
        setpoint(c)
        param_set(c, "SR_ATTITUDE", 100.0)

        # 1. client reading ATTITUDE (100 Hz of simulated time) as fast as it can.
        first = wait(c, "ATTITUDE", 5.0)
        w0, t0, n = time.monotonic(), first.time_boot_ms, 0
        last = first
        next_hb = w0
        while time.monotonic() - w0 < args.seconds:
            if time.monotonic() >= next_hb:
                hb(c)
                setpoint(c)
                next_hb += 0.1
            m = c.recv_match(type="ATTITUDE", blocking=True, timeout=0.1)
            if m is not None:
                last, n = m, n + 1
        w1 = time.monotonic()
        sim = (last.time_boot_ms - t0) / 1000.0
        hbm = wait(c, "HEARTBEAT", 2.0, lambda m: m.get_srcSystem() == 1)
        armed = bool(hbm and hbm.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        mode = hbm.custom_mode if hbm else None
        print(f"client:    {sim / (w1 - w0):9.0f}x real time  ({sim:.0f} sim s in {w1 - w0:.1f} s;"
              f" {n} ATTITUDE read of {sim * 100:.0f} sent at 100 Hz; elevation"
              f" {last.roll * 57.2958:.1f} deg; armed={armed} mode={mode})")
        print(f"load average: {os.getloadavg()}")

        # 2. no client: the vehicle keeps a departed peer for its 10 s timeout, so two silences
        # of different length are measured and the difference is the rate with no peer at all.
        def silence(seconds):
            nonlocal c
            first = wait(c, "ATTITUDE", 5.0)
            w0, t0 = time.monotonic(), first.time_boot_ms
            c.close()
            time.sleep(seconds)
            c = connect(args.port)
            hb(c)
            m = wait(c, "ATTITUDE", 5.0)
            return (m.time_boot_ms - t0) / 1000.0, time.monotonic() - w0, m

        s1, w1, _ = silence(args.silence)
        s2, w2, m = silence(2 * args.silence)
        hbm = wait(c, "HEARTBEAT", 2.0, lambda m: m.get_srcSystem() == 1)
        armed = bool(hbm and hbm.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        mode = hbm.custom_mode if hbm else None
        print(f"no client: {(s2 - s1) / (w2 - w1):9.0f}x real time  (({s2:.0f} - {s1:.0f}) sim s in"
              f" ({w2:.1f} - {w1:.1f}) s of silence; whole {w2:.0f} s incl. the 10 s the departed"
              f" peer is kept: {s2 / w2:.0f}x; elevation {m.roll * 57.2958:.1f} deg;"
              f" armed={armed} mode={mode})")
        print(f"load average: {os.getloadavg()}")
    finally:
        stop(proc, 5)


if __name__ == "__main__":
    main()
