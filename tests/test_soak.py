"""A shortened soak (scripts/soak.py; the one-hour figures are in docs/reliability.md): a
looping mission at --speed max with three ground stations, one of them reading parameters and
sending set-points. Bounded: 400 simulated seconds (about 10 s of wall time for the debug
binary), the script's own --max-wall and a subprocess timeout."""

import json
import math
import os
import subprocess
import sys

from proc_util import REPO, free_udp_port

SIM_SECONDS = 400
HOLD_S = 20.0


def test_soak_loops_the_mission_with_three_ground_stations(vehicle_bin, run_supported):
    env = dict(os.environ, HELI_VEHICLE_BIN=str(vehicle_bin), MAVLINK20="1")
    r = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "soak.py"), "--sim-seconds", str(SIM_SECONDS),
         "--hold", str(HOLD_S), "--max-wall", "90", "--rss-every", "1", "--port",
         str(free_udp_port()), "--json"],
        capture_output=True, text=True, timeout=150, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    loops = out["loop_figures"]
    assert out["mission_seconds"] >= SIM_SECONDS, out
    assert len(loops) >= 3, out
    assert out["armed"] and out["mode"] in (1, 3), out  # HOLD after a loop, or MISSION
    # No overruns, send failures or corrupt frames; no "fell behind".
    assert out["sys_status"]["loop_overruns"] == 0, out["sys_status"]
    assert out["sys_status"]["send_failures"] == 0, out["sys_status"]
    assert out["sys_status"]["errors_comm"] == 0, out["sys_status"]
    assert out["fell_behind_texts"] == 0
    assert out["params_answered"] > 0
    # Settled at the end of every loop, and no error growth from loop to loop (the
    # adaptive controller's integrated error falls from the first loop on).
    for lp in loops:
        assert math.degrees(max(lp["settled_e"], lp["settled_t"])) < 0.5, lp
        assert lp["dzeta_e"] <= 1.5 * loops[0]["dzeta_e"], loops
    # Flat memory: the vehicle's RSS does not grow with the loops.
    rss = out["rss_kb"]
    assert rss["end"] - rss["start"] < 4096, rss
