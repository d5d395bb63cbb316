#!/usr/bin/env python3
"""Soak (docs/reliability.md, "Soak"): a looping mission at `--speed max` with three ground stations.

Starts the release vehicle (`run --speed max`, paper profile, it2, udpin on a loopback port)
and three pymavlink ground stations on 127.0.0.1 (system ids 255, 254, 253), each in its own
thread, each heartbeating every 0.1 s of wall time and consuming the telemetry it is sent:
- A flies: sets FS_GCS_TIMEOUT 600 s / FS_GCS_ACTION 0 (a wall-clock heartbeat is hundreds of
  simulated seconds apart at this speed), uploads a 4-item NAV_ATTITUDE_TIME mission (--hold s each), arms and
  sends MISSION_START; each time the mission completes (MISSION_CURRENT state COMPLETE, the
  vehicle holding the last item's target in HOLD) it records the loop and starts it again;
- B only reads telemetry;
- C also reads one parameter every 0.2 s (PARAM_REQUEST_READ, counting the PARAM_VALUEs that
  answer) and sends a SET_ATTITUDE_TARGET every 1 s (ignored in MISSION: a refusal path).
The vehicle's RSS (/proc/PID/status VmRSS) is sampled every --rss-every wall seconds.

Per loop: ΔZETA_E (∫ e² dt over the loop, NAMED_VALUE_FLOAT ZETA_E), the largest |ERR_E| and
|ERR_T| seen during it, and the settled error: the largest |ERR_E|, |ERR_T| among the samples
taken after the loop completed, while the vehicle holds the target it reached 30 s before.
At the end: RSS start/end/max, loops, first vs last per-loop figures, SYS_STATUS counters
(errors_count1..4: signing refusals, loop overruns, plant refusals, send failures), "fell
behind" STATUSTEXTs, messages each GCS read, wall time, simulated speed, load average.
Every wait is bounded: setup steps by their own timeouts, the run by --max-wall.

Run: cargo build --release --bins && tests/.venv/bin/python scripts/soak.py [--sim-seconds 3600]
"""

import argparse
import collections
import importlib.util
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import threading
import time

# MAVLink 2 dialect module (MISSION_CURRENT's mission_state is an extension field).
os.environ.setdefault("MAVLINK20", "1")
HERE = pathlib.Path(__file__).resolve().parent
spec = importlib.util.spec_from_file_location("speedmax", HERE / "bench-speed-max.py")
sm = importlib.util.module_from_spec(spec)
spec.loader.exec_module(sm)
mav = sm.mav

# (elevation deg, travel deg) of the items, each held --hold s: the loop ends where it starts.
TARGETS = [(20.0, 60.0), (5.0, -30.0), (15.0, 120.0), (10.0, 0.0)]
NAV_ATTITUDE_TIME = 42703
ID = dict(HEARTBEAT=0, SYS_STATUS=1, ATTITUDE=30, MISSION_CURRENT=42, PARAM_VALUE=22,
          STATUSTEXT=253, NAMED_VALUE_FLOAT=251, COMMAND_ACK=77, DEBUG_FLOAT_ARRAY=350)
# msg id: µs of vehicle time (−1 off); the adapted weights (DEBUG_FLOAT_ARRAY) every 5 s.
A_INTERVALS = {30: -1, 83: -1, 375: -1, 350: 5_000_000, 251: 500_000}
PARAMS = ["LQR_ILIM", "SR_ATTITUDE", "FS_GCS_TIMEOUT", "ENV_ELEV_MAX", "SR_DEBUG"]


def msgid(data):
    """MAVLink 2 message id of a datagram, or None."""
    if len(data) < 12 or data[0] != 0xFD:
        return None
    return int.from_bytes(data[7:10], "little")


class Gcs(threading.Thread):
    """A ground station consuming telemetry on its own socket; `on_msg` sees parsed messages
    of the ids in `parse` (others are only counted, so pymavlink keeps up better)."""

    def __init__(self, port, sysid, parse, stop, on_msg=None, extra=None):
        super().__init__(daemon=True)
        self.c = sm.mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=sysid,
                                                source_component=190, dialect="ardupilotmega")
        self.parse, self.stop, self.on_msg, self.extra = parse, stop, on_msg, extra
        self.counts = collections.Counter()
        self.lock = threading.Lock()
        self.error = None

    def send(self, fn, *a):
        with self.lock:
            fn(*a)

    def run(self):
        try:
            self.c.port.settimeout(0.05)
            next_hb = 0.0
            while not self.stop.is_set():
                now = time.monotonic()
                if now >= next_hb:
                    self.send(sm.hb, self.c)
                    next_hb = now + 0.1
                if self.extra is not None:
                    self.extra(self, now)
                try:
                    data = self.c.port.recv(65535)
                except OSError:
                    continue
                mid = msgid(data)
                self.counts[mid] += 1
                if mid in self.parse:
                    with self.lock:
                        msgs = self.c.mav.parse_buffer(data) or []
                    for m in msgs:
                        if self.on_msg is not None:
                            self.on_msg(m)
        except Exception as e:  # reported by the main thread, never swallowed
            self.error = e


class Flyer:
    """What GCS A learns from the vehicle (called from its thread)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.t = 0.0  # vehicle time, s (latest time_boot_ms seen)
        self.err = collections.deque(maxlen=5000)  # (t, ERR_E, ERR_T) from NAMED_VALUE_FLOAT
        self.pending = {}
        self.zeta = (0.0, 0.0)  # (t, ZETA_E)
        self.state = None  # MISSION_CURRENT mission_state
        self.transitions = []  # (new mission_state, t, ZETA_E) as they are seen
        self.mode = None
        self.armed = False
        self.sys_status = None
        self.behind_texts = 0
        self.texts = collections.Counter()
        self.acks = []
        self.chunks = {}  # array_id: (time_usec, floats) of the WEIGHTS messages
        self.weights = []  # (t, the complete weight vector) as they are seen

    def on_msg(self, m):
        typ = m.get_type()
        with self.lock:
            if hasattr(m, "time_boot_ms"):
                self.t = max(self.t, m.time_boot_ms / 1000.0)
            if typ == "NAMED_VALUE_FLOAT":
                t = m.time_boot_ms / 1000.0
                if m.name == "ZETA_E":
                    self.zeta = (t, m.value)
                    # A transition seen before any time-stamped message: it happened just
                    # before this sample.
                    self.transitions = [(st, t if tt is None else tt, m.value if tt is None else z)
                                        for st, tt, z in self.transitions]
                elif m.name in ("ERR_E", "ERR_T"):
                    self.pending[(t, m.name)] = m.value
                    if (t, "ERR_E") in self.pending and (t, "ERR_T") in self.pending:
                        self.err.append((t, self.pending.pop((t, "ERR_E")),
                                         self.pending.pop((t, "ERR_T"))))
                    if len(self.pending) > 16:
                        self.pending.clear()
            elif typ == "MISSION_CURRENT":
                if m.mission_state != self.state:
                    known = self.t > 0.0
                    self.transitions.append((m.mission_state, self.t if known else None,
                                             self.zeta[1] if known else None))
                self.state = m.mission_state
            elif typ == "HEARTBEAT" and m.get_srcSystem() == 1:
                self.mode = m.custom_mode
                self.armed = bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
            elif typ == "SYS_STATUS":
                self.sys_status = (m.errors_comm, m.drop_rate_comm, m.errors_count1,
                                   m.errors_count2, m.errors_count3, m.errors_count4)
            elif typ == "STATUSTEXT":
                text = m.text
                if "fell behind" in text:
                    self.behind_texts += 1
                self.texts[text.split(":")[0][:40]] += 1
            elif typ == "COMMAND_ACK":
                self.acks.append((m.command, m.result))
            elif typ == "DEBUG_FLOAT_ARRAY" and m.name == "WEIGHTS" and 1 <= m.array_id <= 16:
                self.chunks[m.array_id] = (m.time_usec, list(m.data))
                stamps = {ts for ts, _ in self.chunks.values()}
                # Complete when every chunk id 1..k carries the same stamp (k = chunks seen).
                ids = sorted(self.chunks)
                if len(stamps) == 1 and ids == list(range(1, len(ids) + 1)) and len(ids) >= 1:
                    w = [x for i in ids for x in self.chunks[i][1]]
                    if not self.weights or self.weights[-1][0] != m.time_usec / 1e6:
                        self.weights.append((m.time_usec / 1e6, w))
                    del self.weights[:-4000]


def weight_figures(weights, end, before):
    """The adapted weights last seen before the loop's `end`: their norm, and how far they
    moved since the previous loop's (`before`): the norm of the change and its largest entry."""
    full = max((len(w) for _, w in weights), default=0)
    seen = [w for t, w in weights if t <= end and len(w) == full]
    if not seen:
        return dict(weights=None, w_norm=None, dw_norm=None, dw_max=None)
    w = seen[-1]
    out = dict(weights=w, w_norm=math.sqrt(sum(x * x for x in w)), dw_norm=None, dw_max=None)
    if before is not None and len(before) == len(w):
        d = [a - b for a, b in zip(w, before)]
        out.update(dw_norm=math.sqrt(sum(x * x for x in d)), dw_max=max(abs(x) for x in d))
    return out


def upload(c, items, timeout=20.0):
    """Mission upload on an idle (disarmed) vehicle; returns the MISSION_ACK type."""
    c.mav.mission_count_send(1, 1, len(items), mav.MAV_MISSION_TYPE_MISSION)
    deadline = time.monotonic() + timeout
    for _ in range(20 * len(items) + 20):
        left = deadline - time.monotonic()
        if left <= 0:
            break
        m = sm.wait(c, "MISSION_REQUEST_INT", min(left, 1.0))
        if m is None:
            ack = sm.wait(c, "MISSION_ACK", 0.2)
            if ack is not None:
                return ack.type
            c.mav.mission_count_send(1, 1, len(items), mav.MAV_MISSION_TYPE_MISSION)
            continue
        hold, elev, trav = items[m.seq]
        c.mav.mission_item_int_send(1, 1, m.seq, mav.MAV_FRAME_MISSION, NAV_ATTITUDE_TIME, 0, 1,
                                    hold, elev, 0.0, trav, 0, 0, 0.0,
                                    mav.MAV_MISSION_TYPE_MISSION)
        if m.seq == len(items) - 1:
            ack = sm.wait(c, "MISSION_ACK", 2.0)
            if ack is not None:
                return ack.type
    sys.exit("mission upload: no MISSION_ACK")


def rss_kb(pid):
    for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-seconds", type=float, default=3600.0,
                    help="simulated s of looping mission, from the first MISSION_START")
    ap.add_argument("--max-wall", type=float, default=3600.0, help="give up after this many s")
    ap.add_argument("--rss-every", type=float, default=5.0)
    ap.add_argument("--port", type=int, default=14795)
    ap.add_argument("--speed", default="max")
    ap.add_argument("--hold", type=float, default=30.0, help="simulated s each item is held")
    ap.add_argument("--final-hold", type=float, default=0.0,
                    help="after the run, let the last loop finish and hold its end for this many"
                         " simulated s, reporting the travel/elevation error decay over the hold")
    ap.add_argument("--params", default=None, help="the vehicle's --params file (e.g. to"
                    " scale the adaptation gains, IT2_*_GSCALE)")
    ap.add_argument("--json", action="store_true", help="also print the figures as JSON")
    args = ap.parse_args()
    exe = os.environ.get("HELI_VEHICLE_BIN", str(sm.ROOT / "target/release/heli-vehicle"))
    errlog = tempfile.TemporaryFile()
    proc = subprocess.Popen([exe, "run", "--link", f"udpin:127.0.0.1:{args.port}", "--speed",
                             args.speed, "--log-level", "warn"]
                            + (["--params", args.params] if args.params else []),
                            stdout=subprocess.DEVNULL,
                            stderr=errlog)
    stop = threading.Event()
    gcs = []
    try:
        w_start = time.monotonic()
        # Setup on A's socket before its thread starts (sm.wait reads it directly).
        flyer = Flyer()
        a = Gcs(args.port, 255, set(ID.values()), stop, flyer.on_msg)
        sm.greet(a.c)
        sm.param_set(a.c, "FS_GCS_TIMEOUT", 600.0)
        sm.param_set(a.c, "FS_GCS_ACTION", 0.0)
        ack = upload(a.c, [(args.hold, e, t) for e, t in TARGETS])
        if ack != mav.MAV_MISSION_ACCEPTED:
            sys.exit(f"mission upload refused: {ack}")
        # A's own telemetry (per-GCS intervals, vehicle time): the named values at 2 Hz,
        # the bulk streams off, so it reads nearly all it is sent at this speed.
        for mid, interval_us in A_INTERVALS.items():
            ack = sm.command(a.c, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mid, interval_us)
            if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
                sys.exit(f"SET_MESSAGE_INTERVAL {mid}: {ack}")
        ack = sm.command(a.c, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
            sys.exit(f"arm: {ack}")

        rss = [(time.monotonic() - w_start, 0.0, rss_kb(proc.pid))]  # set up and armed
        answered = collections.Counter()
        requested = [0]

        def on_c(m):
            if m.get_type() == "PARAM_VALUE":
                answered[m.param_id] += 1

        def c_extra(g, now, state={"param": 0.0, "sp": 0.0, "k": 0}):
            if now >= state["param"]:
                name = PARAMS[state["k"] % len(PARAMS)]
                g.send(g.c.mav.param_request_read_send, 1, 1, name.encode(), -1)
                state["k"] += 1
                requested[0] += 1
                state["param"] = now + 0.2
            if now >= state["sp"]:
                g.send(sm.setpoint, g.c)
                state["sp"] = now + 1.0

        b = Gcs(args.port, 254, set(), stop)
        c = Gcs(args.port, 253, {ID["PARAM_VALUE"]}, stop, on_c, c_extra)
        gcs = [a, b, c]
        for g in gcs:
            g.start()

        def start_mission():
            a.send(a.c.mav.command_long_send, 1, 1, mav.MAV_CMD_MISSION_START, 0,
                   0, 0, 0, 0, 0, 0, 0)

        start_mission()
        loops = []
        running = None  # the loop in flight: start (t, ZETA_E), then end (t, ZETA_E)
        mission_t0 = None  # vehicle time the first loop started
        next_rss = time.monotonic() + args.rss_every
        last_start_sent = time.monotonic()
        while True:
            now = time.monotonic()
            if now - w_start > args.max_wall:
                print(f"stopped by --max-wall {args.max_wall:.0f} s")
                break
            if proc.poll() is not None:
                sys.exit(f"vehicle exited with {proc.returncode}")
            for g in gcs:
                if g.error is not None:
                    raise g.error
            if now >= next_rss:
                rss.append((now - w_start, flyer.t, rss_kb(proc.pid)))
                next_rss += args.rss_every
            with flyer.lock:
                t, errs = flyer.t, list(flyer.err)
                weights = list(flyer.weights)
                n = next((i for i, x in enumerate(flyer.transitions) if x[1] is None),
                         len(flyer.transitions))
                transitions, flyer.transitions = flyer.transitions[:n], flyer.transitions[n:]
            for st, tt, z in transitions:
                if st == mav.MISSION_STATE_ACTIVE and running is None:
                    running = dict(start=tt, z0=z)
                    if mission_t0 is None:
                        mission_t0 = tt
                elif st == mav.MISSION_STATE_COMPLETE and running is not None:
                    running.setdefault("end", tt)
                    running.setdefault("z1", z)
            over = mission_t0 is not None and t - mission_t0 >= args.sim_seconds
            if over and args.final_hold > 0:
                if loops and loops[-1].get("final") and t >= loops[-1]["end"] + args.final_hold:
                    break
            elif over and (running is None or "end" not in running):
                break
            if running is not None and "end" in running:
                after = [e for e in errs if e[0] > running["end"]]
                if len(after) >= 3:
                    during = [e for e in errs if running["start"] <= e[0] <= running["end"]]
                    # A transition seen late (its on-change MISSION_CURRENT lost, the 1 Hz one
                    # seen) shifts the window: a late start misses a transient's beginning.
                    span = running["end"] - running["start"]
                    loops.append(dict(
                        start=running["start"], end=running["end"],
                        exact=abs(span - args.hold * len(TARGETS)) <= 1.0,
                        dzeta_e=running["z1"] - running["z0"],
                        settled_e=max(abs(e[1]) for e in after),
                        settled_t=max(abs(e[2]) for e in after),
                        samples_during=len(during),
                        max_e=max((abs(e[1]) for e in during), default=float("nan")),
                        max_t=max((abs(e[2]) for e in during), default=float("nan")),
                        **weight_figures(weights, running["end"],
                                         loops[-1]["weights"] if loops else None)))
                    running = None
                    if over and args.final_hold > 0:
                        loops[-1]["final"] = True  # not restarted: the hold follows
                        continue
                    start_mission()
                    last_start_sent = now
            elif running is None and now - last_start_sent > 1.0 and not (
                    loops and loops[-1].get("final")):
                # MISSION_START lost (UDP, a flooded socket): ask again.
                start_mission()
                last_start_sent = now
            time.sleep(0.01)
        w_end = time.monotonic()
        decay = []
        if loops and loops[-1].get("final"):
            # |error| at these simulated seconds after the last loop ended (nearest sample).
            with flyer.lock:
                errs = list(flyer.err)
            end = loops[-1]["end"]
            for dt in (0.5, 1, 2, 5, 10, 20, 30, 60, 120, 300, 600):
                if dt <= args.final_hold:
                    e = min(errs, key=lambda e: abs(e[0] - end - dt))
                    decay.append(dict(after=dt, t=e[0] - end, e_elev=abs(e[1]), e_trav=abs(e[2])))
        rss.append((w_end - w_start, flyer.t, rss_kb(proc.pid)))
        stop.set()
        for g in gcs:
            g.join(timeout=5)
        with flyer.lock:
            sim_t, sys_status, behind = flyer.t, flyer.sys_status, flyer.behind_texts
            mode, armed, texts = flyer.mode, flyer.armed, dict(flyer.texts)
        sm.stop(proc)
        errlog.seek(0)
        stopped = [ln for ln in errlog.read().decode(errors="replace").splitlines()
                   if "stopped at" in ln]
        kb = [r[2] for r in rss if r[2] is not None]
        deg = math.degrees
        out = dict(
            sim_seconds=sim_t, mission_seconds=sim_t - (mission_t0 or sim_t),
            wall_seconds=w_end - w_start, speed=sim_t / (w_end - w_start),
            rss_kb=dict(start=kb[0], end=kb[-1], max=max(kb), samples=len(kb)),
            rss_series=rss,
            loops=len(loops), loop_figures=loops, final_hold_decay=decay,
            sys_status=dict(zip(["errors_comm", "drop_rate_comm", "signing_refusals",
                                 "loop_overruns", "plant_refusals", "send_failures"],
                                sys_status or [])),
            fell_behind_texts=behind, statustext_kinds=texts, mode=mode, armed=armed,
            params_requested=requested[0], params_answered=sum(answered.values()),
            read={n: sum(g.counts.values()) for n, g in zip("ABC", gcs)},
            vehicle_stop=stopped[-1] if stopped else None, load_average=os.getloadavg())
        print(f"{sim_t:.0f} sim s in {w_end - w_start:.0f} wall s ({sim_t / (w_end - w_start):.0f}x),"
              f" of which {out['mission_seconds']:.0f} s looping the mission: {len(loops)} loops;"
              f" ended armed={armed} mode={mode}")
        print(f"RSS kB: start {kb[0]} end {kb[-1]} max {max(kb)} ({len(kb)} samples)")
        for name, lp in [("first", loops[0] if loops else None),
                         ("second", loops[1] if len(loops) > 1 else None),
                         ("last", loops[-1] if loops else None)]:
            if lp is not None:
                print(f"{name} loop (t {lp['start']:.0f}-{lp['end']:.0f} s): dZETA_E"
                      f" {lp['dzeta_e']:.6g} rad^2 s; settled |e_elev| {deg(lp['settled_e']):.3g} deg"
                      f" |e_trav| {deg(lp['settled_t']):.3g} deg; max during |e_elev|"
                      f" {deg(lp['max_e']):.3g} |e_trav| {deg(lp['max_t']):.3g} deg"
                      f" ({lp['samples_during']} samples)")
        for i, lp in enumerate(loops):
            print(f"  loop {i + 1}: t {lp['start']:.1f}-{lp['end']:.1f} s"
                  f"{'' if lp['exact'] else ' (window inexact)'}, dZETA_E {lp['dzeta_e']:.4g},"
                  f" settled {deg(lp['settled_e']):.2g}/{deg(lp['settled_t']):.2g} deg,"
                  f" max {deg(lp['max_e']):.3g}/{deg(lp['max_t']):.3g} deg"
                  + (f", |w| {lp['w_norm']:.6g}" if lp["w_norm"] is not None else "")
                  + (f", |dw| {lp['dw_norm']:.3g} (max {lp['dw_max']:.3g})"
                     if lp["dw_norm"] is not None else ""))
        for d in decay:
            print(f"  {d['t']:.1f} s after the last loop: |e_elev| {deg(d['e_elev']):.3g} deg"
                  f" |e_trav| {deg(d['e_trav']):.3g} deg")
        print(f"vehicle: {stopped[-1] if stopped else 'no stop line'}")
        print(f"SYS_STATUS: {out['sys_status']}; 'fell behind' texts: {behind}")
        print(f"GCS datagrams read: {out['read']}; PARAM_VALUE answers to C: {out['params_answered']}"
              f" of {out['params_requested']} reads")
        print(f"STATUSTEXT kinds: {texts}")
        print(f"load average: {out['load_average']}")
        if args.json:
            print(json.dumps(out))
    finally:
        stop.set()
        sm.stop(proc)


if __name__ == "__main__":
    main()
