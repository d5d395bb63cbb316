#!/usr/bin/env python3
"""Pacing at `--speed 1` (docs/performance.md, "Vehicle I/O and pacing"): period error and drift.

Starts the release vehicle at `--speed 1` (100 Hz, disarmed: the pacer is the same armed or
not), sets SR_ATTITUDE 100 Hz and records, for --seconds of wall time, each ATTITUDE's
`time_boot_ms` and its arrival time (monotonic, taken right after `recv` of the raw datagram;
`time_boot_ms` is read from the payload bytes so pymavlink's parse does not add jitter).
Prints inter-arrival period error |Δarrival − 10 ms| p50/p99/max, drift (arrival − vehicle
time, median over the last tenth of the run minus median over the first tenth) and the load
average, idle and, with --load, with a busy-loop process on the side; each --exe in turn.

Run: tests/.venv/bin/python scripts/bench-pacing.py [--seconds 60] [--load] [--exe BIN]... [--parallel]
"""

import argparse
import importlib.util
import os
import pathlib
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
spec = importlib.util.spec_from_file_location("speedmax", HERE / "bench-speed-max.py")
sm = importlib.util.module_from_spec(spec)
spec.loader.exec_module(sm)


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(p / 100.0 * len(xs)))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--port", type=int, default=14791)
    ap.add_argument("--load", action="store_true", help="run a busy loop in another process")
    ap.add_argument("--exe", action="append",
                    help="vehicle binary to measure (repeat: each in turn, for a side-by-side"
                         " comparison; default $HELI_VEHICLE_BIN or target/release)")
    ap.add_argument("--parallel", action="store_true",
                    help="measure the --exe binaries at the same time (one process each, ports"
                         " --port, --port + 1, ...), so they see the same load")
    args = ap.parse_args()
    exes = args.exe or [os.environ.get("HELI_VEHICLE_BIN",
                                       str(sm.ROOT / "target/release/heli-vehicle"))]
    if not args.parallel:
        for exe in exes:
            measure(exe, args)
        return
    children = [subprocess.Popen(
        [sys.executable, __file__, "--seconds", str(args.seconds), "--port", str(args.port + i),
         "--exe", exe] + (["--load"] if args.load else []),
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        for i, exe in enumerate(exes)]
    for child in children:
        out, _ = child.communicate(timeout=args.seconds + 60)
        print(out, end="")


def measure(exe, args):
    proc = subprocess.Popen([exe, "run", "--link", f"udpin:127.0.0.1:{args.port}", "--speed",
                             "1", "--log-level", "warn"], stdout=subprocess.DEVNULL)
    busy = None
    try:
        c = sm.greet(sm.connect(args.port))
        sm.param_set(c, "SR_ATTITUDE", 100.0)
        if args.load:
            busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        c.port.settimeout(0.5)
        rows = []
        t_end = time.monotonic() + args.seconds
        next_hb = time.monotonic()
        while time.monotonic() < t_end and len(rows) < 200 * args.seconds:
            if time.monotonic() >= next_hb:
                sm.hb(c)
                next_hb += 0.5
            try:
                data = c.port.recv(65535)
            except OSError:
                continue
            now = time.monotonic_ns()
            if len(data) >= 12 and data[0] == 0xFD and int.from_bytes(data[7:10], "little") == 30:
                # MAVLink 2 trims trailing zero bytes: pad the payload before reading field 0.
                payload = data[10:10 + data[1]] + bytes(4)
                rows.append((int.from_bytes(payload[:4], "little"), now))
        if len(rows) < 100:
            sys.exit(f"only {len(rows)} ATTITUDE")
        err = [abs((b[1] - a[1]) / 1e6 - 10.0) for a, b in zip(rows, rows[1:])]
        vstep = [b[0] - a[0] for a, b in zip(rows, rows[1:])]
        # Drift: how far arrival fell behind vehicle time from the first tenth of the run to the
        # last (medians, so one late datagram at either end is not a drift).
        lag = [r[1] / 1e6 - r[0] for r in rows]
        tenth = max(1, len(lag) // 10)
        drift = pct(lag[-tenth:], 50) - pct(lag[:tenth], 50)
        print(f"{exe}: {'loaded' if args.load else 'idle'}: {len(rows)} ATTITUDE in"
              f" {args.seconds:.0f} s;"
              f" period error p50 {pct(err, 50):.3f} ms p99 {pct(err, 99):.3f} ms"
              f" max {max(err):.3f} ms; time_boot_ms steps != 10: {sum(v != 10 for v in vstep)};"
              f" drift {drift:+.1f} ms; load average {os.getloadavg()}")
    finally:
        if busy is not None:
            busy.kill()
            busy.wait(timeout=5)
        sm.stop(proc, 5)


if __name__ == "__main__":
    main()
