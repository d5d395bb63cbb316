#!/usr/bin/env python3
"""Instructions per control tick of `heli-vehicle run --speed max`, armed and flying, with no
client (docs/performance.md, "Speed max without a client"): the vehicle runs under
`valgrind --tool=callgrind`; a pymavlink ground station arms it and enters TRACK as
scripts/bench-speed-max.py does, then closes its socket. Once the vehicle has forgotten the
peer (its 10 s peer timeout, wall time) the counters are zeroed (`callgrind_control -z`),
--seconds of wall time are counted, and the vehicle is stopped. The callgrind file holds only
that window: total instructions / calls of `VehicleCore::step` is the figure.

Run: cargo build --release --bins && tests/.venv/bin/python scripts/profile-speed-max.py \
        --out /tmp/speed.callgrind && callgrind_annotate /tmp/speed.callgrind | head -60
"""

import argparse
import importlib.util
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("bench", ROOT / "scripts/bench-speed-max.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)
mav = bench.mav


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="wall seconds counted")
    ap.add_argument("--out", default="callgrind.out.speed-max", help="callgrind output file")
    ap.add_argument("--port", type=int, default=14791)
    ap.add_argument("--exe", default=os.environ.get(
        "HELI_VEHICLE_BIN", str(ROOT / "target/release/heli-vehicle")))
    ap.add_argument("vehicle_args", nargs="*", help="more `run` options (after --)")
    args = ap.parse_args()
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={args.out}",
           args.exe, "run", "--link", f"udpin:127.0.0.1:{args.port}", "--speed", "max",
           "--log-level", "warn", *args.vehicle_args]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        c = bench.connect(args.port)
        bench.hb(c)
        if bench.wait(c, "HEARTBEAT", 60.0, lambda m: m.get_srcSystem() == 1) is None:
            sys.exit("no vehicle heartbeat")
        bench.param_set(c, "FS_GCS_TIMEOUT", 600.0)
        bench.param_set(c, "FS_GCS_ACTION", 0.0)
        ack = bench.command(c, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
            sys.exit(f"arm: {ack}")
        bench.setpoint(c)
        ack = bench.command(c, mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                            bench.TRACK)
        if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
            sys.exit(f"TRACK: {ack}")
        bench.setpoint(c)
        c.close()
        time.sleep(12.0)  # > the 10 s peer timeout: nobody left to send to
        subprocess.run(["callgrind_control", "-z", str(proc.pid)], check=True,
                       stdout=subprocess.DEVNULL)
        time.sleep(args.seconds)
        # Still flying at the end? A new socket asks for a HEARTBEAT (after the window).
        c = bench.connect(args.port)
        bench.hb(c)
        hbm = bench.wait(c, "HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == 1)
        armed = bool(hbm and hbm.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        print(f"armed at the end: {armed}, mode {hbm.custom_mode if hbm else None}")
    finally:
        bench.stop(proc, 60)


if __name__ == "__main__":
    main()
