"""A real third-party client: MAVSDK (the pinned `mavsdk` wheel, its C++ core) against the vehicle.

Each test starts a vehicle on a loopback port, a pymavlink ground station that watches it (the
witness: HEARTBEAT mode and armed state, PARAM_VALUE, the stored mission), and MAVSDK in a
child process (tests/mavsdk_client.py; MAVSDK 4 has no mavsdk_server, its core runs inside the
client process, so the child is what is bounded and killed). What MAVSDK cannot do with this
vehicle, and why, is in docs/protocol.md "MAVSDK".

A missing mavsdk package or native core fails the module; it is never skipped.
"""

import json
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import heartbeats
from vehicle_util import HOLD, LAND, MISSION, STANDBY, TRACK, connect, download, mav, param_get

HERE = Path(__file__).resolve().parent
CLIENT = HERE / "mavsdk_client.py"
CLIENT_TIMEOUT_S = 60.0
MAVSDK_PIN = "4.1.0"


@pytest.fixture(scope="module")
def mavsdk_present():
    """Fail loudly (never skip) without the pinned mavsdk and its native core."""
    probe = ("import mavsdk, importlib.metadata as m, pathlib; "
             "from mavsdk.cmavsdk_loader import _cmavsdk_lib; "
             "print(m.version('mavsdk'), _cmavsdk_lib._name)")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=30)
    if r.returncode != 0:
        pytest.fail(f"mavsdk=={MAVSDK_PIN} (tests/requirements.txt) is not importable with its "
                    f"native core: {r.stderr[-1500:]}")
    version, lib = r.stdout.split()
    assert version == MAVSDK_PIN, f"mavsdk {version} installed, {MAVSDK_PIN} pinned"
    assert Path(lib).is_file(), f"mavsdk's native core {lib} is missing"
    return version


class Witness:
    """A pymavlink ground station's record of the vehicle's HEARTBEATs (CLOCK_MONOTONIC s,
    custom mode, armed), read in a thread that also heartbeats, until `stop`."""

    def __init__(self, conn):
        self.conn, self.seen, self.stop = conn, [], threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)

    def run(self):
        for _ in range(1_000_000):
            if self.stop.is_set():
                return
            m = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
            if m is not None and m.get_srcSystem() == 1:
                armed = bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
                self.seen.append((time.monotonic(), m.custom_mode, armed))

    def modes(self, t0, t1):
        return [(mode, armed) for t, mode, armed in self.seen if t0 <= t <= t1]


def witness_conn(v):
    """The pymavlink ground station. It reads nothing while MAVSDK works: the telemetry queued
    meanwhile (~280 datagrams/s) would fill a default receive buffer, and the kernel would then
    drop the reply to its next request (seen: a PARAM_VALUE lost), so the buffer is large."""
    conn = connect(v)
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
    return conn


def run_client(port, scenario, workdir):
    """Run the MAVSDK child to its end (bounded; killed on timeout); its steps by name."""
    err_path = Path(workdir) / f"mavsdk-{scenario}.stderr"
    with open(err_path, "wb") as err:
        proc = subprocess.Popen([sys.executable, str(CLIENT), str(port), scenario],
                                stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL)
        try:
            out, _ = proc.communicate(timeout=CLIENT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate(timeout=10)
            pytest.fail(f"MAVSDK client did not finish within {CLIENT_TIMEOUT_S} s: "
                        f"{out.decode(errors='replace')[-2000:]}")
        finally:
            if proc.poll() is None:  # whatever went wrong here, the child does not outlive it
                proc.kill()
                proc.wait(timeout=10)
    lines = [json.loads(line) for line in out.decode().splitlines() if line.startswith("{")]
    steps = {s["step"]: s for s in lines}
    log = err_path.read_text(errors="replace")[-3000:]
    assert proc.returncode == 0 and "done" in steps, f"MAVSDK client: rc {proc.returncode}\n{lines}\n{log}"
    return steps


def test_mavsdk_telemetry_parameters_and_mission_transfer(vehicle, mavsdk_present):
    v = vehicle()
    conn = witness_conn(v)
    with heartbeats(conn, 0.5):
        steps = run_client(v.port, "data", v.workdir)
        assert steps["version"]["value"] == f"v{mavsdk_present}"
        assert steps["discovered"]["value"] == 1
        # Telemetry: MAVSDK discovered the autopilot by its HEARTBEAT and decoded ATTITUDE.
        assert steps["attitude"]["ok"], steps["attitude"]
        assert steps["connected"]["ok"]
        # Parameters: read, set, read back; the witness reads MAVSDK's value too.
        assert steps["param_get_before"]["value"] == pytest.approx(5.0)
        assert steps["param_set"]["ok"], steps["param_set"]
        assert steps["param_get_after"]["value"] == pytest.approx(3.25)
        assert param_get(conn, "REF_WN").param_value == pytest.approx(3.25)
        # An unknown name gets no PARAM_VALUE (the parameter protocol's rule): MAVSDK times out.
        assert "TIMEOUT" in steps["param_get_unknown"]["error"]
        # The whole list: every parameter the vehicle has (all REAL32).
        n_params = param_get(conn, "REF_WN").param_count
        assert steps["param_all"]["value"] == n_params
        # Mission: MAVSDK's upload is what the witness downloads and what MAVSDK downloads.
        assert steps["mission_upload"]["ok"], steps["mission_upload"]
        want = [[0, 2, 42703, 4.0, 10.0, 0.0, 0.0], [1, 2, 42703, 4.0, 12.0, 0.0, 20.0],
                [2, 2, 42703, 4.0, 8.0, 0.0, -10.0]]
        assert steps["mission_download"]["value"] == want
        got = download(conn)
        assert [[m.seq, m.frame, m.command, m.param1, m.param2, m.param3, m.param4]
                for m in got] == want
        # Component metadata over MAVLink FTP: every parameter described. MAVSDK's burst
        # download kept one packet per burst while the vehicle gave them all one seq.
        names = steps["metadata_parameters"]["value"]
        assert names is not None and len(names) == n_params and "REF_WN" in names, \
            steps["metadata_parameters"]


def test_mavsdk_arms_flies_offboard_set_points_and_its_hold_is_refused(vehicle, mavsdk_present):
    """hold() sends PX4's DO_SET_MODE(129, 4, 3) (AUTO/LOITER): refused, the vehicle stays in
    HOLD (it used to read mode 4 = LAND). offboard.start() (PX4 mode 6) and
    mission_raw.start_mission() (PX4 4/4) are refused the same way; the vehicle's own mode
    numbers and MISSION_START sent through MAVSDK work, and so do its attitude set-points,
    set_current_mission_item and land()."""
    v = vehicle()
    conn = witness_conn(v)
    witness = Witness(conn)
    with heartbeats(conn, 0.5):
        witness.thread.start()
        try:
            s = run_client(v.port, "modes", v.workdir)
        finally:
            witness.stop.set()
            witness.thread.join(timeout=5)
    assert s["mission_upload"]["ok"] and s["arm"]["ok"] and s["armed_seen"]["ok"], s
    # From the arm to MAVSDK's land() (the time it was sent: a HEARTBEAT in LAND may arrive
    # before land() returns): armed the whole time, never LAND or STANDBY.
    flown = witness.modes(s["armed_seen"]["t"] + 0.3, s["land_sent"]["t"])
    assert flown and all(armed for _, armed in flown), flown
    assert not {LAND, STANDBY} & {mode for mode, _ in flown}, flown
    # hold(), offboard.start(), start_mission(): DENIED, and the vehicle stays in HOLD.
    assert "COMMAND_DENIED" in s["hold"]["error"]
    assert "COMMAND_DENIED" in s["offboard_start"]["error"]
    assert "DENIED" in s["mission_start"]["error"]
    held = witness.modes(s["hold"]["t"] + 0.2, s["set_mode_track"]["t"] - 0.1)
    assert held and {mode for mode, _ in held} == {HOLD}, held
    # The vehicle's own TRACK through MAVSDK's MavlinkDirect, then MAVSDK's offboard attitude
    # set-points (elevation = roll 10°, travel = yaw 20°) fly it.
    assert s["set_mode_track"]["value"] == mav.MAV_RESULT_ACCEPTED
    tracked = witness.modes(s["set_mode_track"]["t"] + 0.3, s["offboard_flown"]["t"])
    assert tracked and {mode for mode, _ in tracked} == {TRACK}, tracked
    flown_to = s["offboard_flown"]["value"]
    assert flown_to["roll_deg"] > 5.0 and flown_to["yaw_deg"] > 10.0, flown_to
    # MISSION_START through MAVSDK flies the uploaded mission; land() is NAV_LAND → LAND.
    assert s["mission_start_command"]["value"] == mav.MAV_RESULT_ACCEPTED
    in_mission = witness.modes(s["mission_start_command"]["t"] + 0.3, s["land_sent"]["t"])
    assert in_mission and {mode for mode, _ in in_mission} == {MISSION}, in_mission
    # mission_raw.set_current_mission_item: the vehicle jumps, MAVSDK's progress follows.
    assert s["mission_set_current"]["ok"], s["mission_set_current"]
    assert s["mission_progress"]["ok"], s["mission_progress"]
    assert s["land"]["ok"], s["land"]
    assert LAND in {mode for mode, _ in witness.modes(s["land_sent"]["t"], s["done"]["t"] + 1.0)}
    assert s["disarm"]["ok"], s["disarm"]
