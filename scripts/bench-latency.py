#!/usr/bin/env python3
"""Set-point latency at `--speed 1` (docs/performance.md, "Set-point latency"), whole process.

From a SET_ATTITUDE_TARGET datagram sent by a pymavlink ground station to the first rotor
command that uses it: the HIL_ACTUATOR_CONTROLS on the wire to the plant. The plant is
`heli-sim serve` (paper profile, lockstep); this script relays the HIL link between it and the
vehicle (vehicle → relay → simulator and back) and timestamps every HIL_ACTUATOR_CONTROLS when
it arrives (monotonic clock, right after `recv`, in the relay's thread). The vehicle flies
TRACK; every --gap s the travel set-point steps between 20° and 40° (elevation 10°), at a phase
against the 10 ms tick that varies from step to step.

Which command uses a set-point: a received set-point changes the state machine's target at
once, and the next control tick sends NAMED_VALUE_FLOAT TRAV_TGT (the target; SR_DEBUG 100 Hz:
every tick) before its pilot step, whose rotor command is that tick's HIL_ACTUATOR_CONTROLS.
So the first TRAV_TGT showing the new target names the tick (`time_boot_ms`), and that tick's
command is the one whose `time_usec` is the tick time plus the plant clock's offset (constant
while armed: the median over ticks of a command's `time_usec` minus the `time_boot_ms` of the
TRAV_TGT that arrived last before it). Rotor command values are no use for this: the flight
reference is jerk-limited, so the first command using a step differs from the one before by
less than the sensor noise does.

Prints latency p50/p99/max over --steps, how many steps were found, and the load average. The
floor is the wait for the next control tick (uniform over one 10 ms period for set-points
arriving at random phases): inputs change only at tick boundaries, by design.

Run: cargo build --release --bins && tests/.venv/bin/python scripts/bench-latency.py [--steps 200]
(binaries from $HELI_BIN_DIR, default target/release; the vehicle from $HELI_VEHICLE_BIN if set)
"""

import argparse
import bisect
import importlib.util
import math
import os
import pathlib
import select
import socket
import struct
import subprocess
import sys
import threading
import time

HERE = pathlib.Path(__file__).resolve().parent
spec = importlib.util.spec_from_file_location("speedmax", HERE / "bench-speed-max.py")
sm = importlib.util.module_from_spec(spec)
spec.loader.exec_module(sm)
mav = sm.mav
HIL_ACTUATOR_CONTROLS = 93
NAMED_VALUE_FLOAT = 251


def payload(data, pad):
    """(message id, payload zero-padded to `pad`) of a MAVLink 2 datagram, or (None, b"")."""
    if len(data) < 12 or data[0] != 0xFD:
        return None, b""
    # MAVLink 2 trims trailing zero bytes of the payload.
    return int.from_bytes(data[7:10], "little"), data[10:10 + data[1]] + bytes(pad)


class Relay(threading.Thread):
    """HIL link relay: the vehicle sends to `self.port`, forwarded to the simulator at
    `sim_port` and back. Records (arrival ns, time_usec) of every HIL_ACTUATOR_CONTROLS."""

    def __init__(self, sim_port):
        super().__init__(daemon=True)
        self.vside = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vside.bind(("127.0.0.1", 0))
        self.port = self.vside.getsockname()[1]
        self.sside = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sside.connect(("127.0.0.1", sim_port))
        self.vehicle = None
        self.commands = []
        self.stop = threading.Event()

    def run(self):
        while not self.stop.is_set():
            ready, _, _ = select.select([self.vside, self.sside], [], [], 0.1)
            for s in ready:
                data, addr = s.recvfrom(65535)
                now = time.monotonic_ns()
                if s is self.vside:
                    self.vehicle = addr
                    self.sside.send(data)
                    mid, p = payload(data, 8)
                    if mid == HIL_ACTUATOR_CONTROLS:
                        self.commands.append((now, struct.unpack_from("<Q", p)[0]))
                elif self.vehicle is not None:
                    self.vside.sendto(data, self.vehicle)


class Targets(threading.Thread):
    """Reads the ground station's socket raw: (arrival ns, time_boot_ms, TRAV_TGT rad)."""

    def __init__(self, conn):
        super().__init__(daemon=True)
        self.conn = conn
        self.rows = []
        self.stop = threading.Event()

    def run(self):
        self.conn.port.settimeout(0.1)
        while not self.stop.is_set():
            try:
                data = self.conn.port.recv(65535)
            except OSError:
                continue
            now = time.monotonic_ns()
            mid, p = payload(data, 18)
            if mid == NAMED_VALUE_FLOAT and p[8:16] == b"TRAV_TGT":
                t_ms, value = struct.unpack_from("<If", p)
                self.rows.append((now, t_ms, value))


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(p / 100.0 * len(xs)))]


def setpoint(c, travel_deg, elevation_deg=10.0):
    r, y = math.radians(elevation_deg) / 2, math.radians(travel_deg) / 2
    q = [math.cos(r) * math.cos(y), math.sin(r) * math.cos(y), math.sin(r) * math.sin(y),
         math.cos(r) * math.sin(y)]
    c.mav.set_attitude_target_send(0, 1, 1, 1 | 2 | 4 | 64, q, 0, 0, 0, 0)


def analyse(sends, targets, commands):
    """Latency of each step (ms), how many were not found, and the share of commands whose
    offset is the median one (how well arrival order pairs ticks)."""
    # The plant clock's offset: each command against the TRAV_TGT that arrived last before it.
    arrivals = [r[0] for r in targets]
    offsets = []
    for now, t_us in commands:
        i = bisect.bisect_left(arrivals, now) - 1
        if i >= 0:
            offsets.append(t_us - 1000 * targets[i][1])
    if not offsets:
        return [], len(sends), 0.0
    offset = pct(offsets, 50)
    agree = sum(o == offset for o in offsets) / len(offsets)
    by_time = {t_us: now for now, t_us in commands}
    lat, missed = [], 0
    for t0, want in sends:
        first = next((r for r in targets if r[0] >= t0 and abs(r[2] - want) < 1e-3), None)
        cmd = by_time.get(1000 * first[1] + offset) if first else None
        if cmd is None:
            missed += 1
        else:
            lat.append((cmd - t0) / 1e6)
    return lat, missed, agree


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--gap", type=float, default=0.3, help="wall s between set-point steps")
    ap.add_argument("--port", type=int, default=14796)
    ap.add_argument("--sim-port", type=int, default=14797)
    args = ap.parse_args()
    sys.setswitchinterval(1e-4)  # the reading threads get the GIL soon after their datagram
    bins = pathlib.Path(os.environ.get("HELI_BIN_DIR", str(sm.ROOT / "target/release")))
    sim = subprocess.Popen([str(bins / "heli-sim"), "serve", "--link",
                            f"udpin:127.0.0.1:{args.sim_port}", "--profile", "paper"],
                           stdout=subprocess.DEVNULL)
    relay = Relay(args.sim_port)
    relay.start()
    exe = os.environ.get("HELI_VEHICLE_BIN", str(bins / "heli-vehicle"))
    proc = subprocess.Popen([exe, "run", "--plant",
                             f"hil:udpout:127.0.0.1:{relay.port}", "--link",
                             f"udpin:127.0.0.1:{args.port}", "--speed", "1", "--log-level",
                             "warn"], stdout=subprocess.DEVNULL)
    reader = None
    try:
        c = sm.greet(sm.connect(args.port))
        sm.param_set(c, "SR_DEBUG", 100.0)
        ack = sm.command(c, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
            sys.exit(f"arm: {ack}")
        ack = sm.command(c, mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                         sm.TRACK)
        if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
            sys.exit(f"TRACK: {ack}")
        setpoint(c, 30.0)
        reader = Targets(c)
        reader.start()
        time.sleep(1.0)
        sends = []
        next_hb = time.monotonic()
        for k in range(args.steps):
            # A phase against the 10 ms tick that walks through it: 1.37 ms more each step.
            t_next = time.monotonic() + args.gap + (k * 0.00137) % 0.01
            while time.monotonic() < t_next:
                if time.monotonic() >= next_hb:
                    sm.hb(c)
                    next_hb += 0.5
                time.sleep(0.002)
            travel = 40.0 if k % 2 == 0 else 20.0
            sends.append((time.monotonic_ns(), math.radians(travel)))
            setpoint(c, travel)
        time.sleep(0.2)
        lat, missed, agree = analyse(sends, list(reader.rows), list(relay.commands))
        if not lat:
            sys.exit(f"no step found in {len(sends)} ({len(relay.commands)} rotor commands,"
                     f" {len(reader.rows)} TRAV_TGT seen)")
        print(f"set-point latency over {len(lat)} of {len(sends)} steps ({missed} not found):"
              f" p50 {pct(lat, 50):.3f} ms p99 {pct(lat, 99):.3f} ms max {max(lat):.3f} ms"
              f" min {min(lat):.3f} ms; ticks paired at the median offset {100 * agree:.1f} %;"
              f" load average {os.getloadavg()}")
    finally:
        for t in (reader, relay):
            if t is not None:
                t.stop.set()
        for p in (proc, sim):
            sm.stop(p)


if __name__ == "__main__":
    main()
