"""A MAVSDK ground station in its own process, driven by tests/test_mavsdk.py.

MAVSDK 4.x runs its C++ core in-process (libcmavsdk through ctypes; there is no
mavsdk_server any more), so the test runs this script as a child process: a hang in the C++
core is then bounded by the test's timeout and ended by killing the child, never the test
runner. Every MAVSDK call used here is bounded by MAVSDK itself (its command and transfer
timeouts); the discovery wait is bounded by `first_autopilot(timeout)`.

    python mavsdk_client.py PORT SCENARIO

Prints one JSON object per line on stdout: {"step": name, "t": CLOCK_MONOTONIC s, "ok": bool,
"value": ..., "error": "..."}; the test compares the `t` of each step with what its own
pymavlink ground station saw the vehicle do (both clocks are the machine's CLOCK_MONOTONIC).
MAVSDK's own log goes to stderr. Exit status 0 when the scenario ran to its end (whatever
each step's outcome: the test judges them), 2 when no autopilot was discovered.
"""

import json
import sys
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.component_metadata import ComponentMetadata, MetadataType
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw
from mavsdk.plugins.offboard import Attitude, Offboard
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import Telemetry

NAV_ATTITUDE_TIME = 42703
MAV_FRAME_MISSION = 2
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_MISSION_START = 300
TRACK = 2
DISCOVERY_TIMEOUT_S = 10.0
# MAVSDK fetches general.json and parameters.json (~35 kB) over MAVLink FTP burst reads in
# well under a second; with the burst's packets all carrying one seq it took ~75 s.
METADATA_TIMEOUT_S = 15.0


def emit(step, ok, value=None, error=None):
    print(json.dumps(dict(step=step, t=time.monotonic(), ok=ok, value=value, error=error)),
          flush=True)


def call(step, fn):
    """Run one MAVSDK call; its outcome (value or the MAVSDK error) becomes a line."""
    try:
        value = fn()
    except Exception as e:  # noqa: BLE001 -- every MAVSDK error is a result to report
        emit(step, False, error=f"{type(e).__name__}: {e}")
        return None
    emit(step, True, value=value if isinstance(value, (int, float, str, list, dict)) else str(value))
    return value


def wait_for(pred, timeout):
    """Poll `pred` every 20 ms for at most `timeout` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def mission_items():
    """Three NAV_ATTITUDE_TIME items (hold s, elevation °, travel °) as MAVSDK sends them."""
    steps = [(4.0, 10.0, 0.0), (4.0, 12.0, 20.0), (4.0, 8.0, -10.0)]
    return [MissionItem(seq, MAV_FRAME_MISSION, NAV_ATTITUDE_TIME, 1 if seq == 0 else 0, 1,
                        hold, elev, 0.0, trav, 0, 0, 0.0, 0)
            for seq, (hold, elev, trav) in enumerate(steps)]


def item_tuple(it):
    return [it.seq, it.frame, it.command, it.param1, it.param2, it.param3, it.param4]


def command_long(direct, sysid, cmd, *params):
    """COMMAND_LONG through MAVSDK's MavlinkDirect; returns the ACK's MAV_RESULT."""
    p = list(params) + [0.0] * (7 - len(params))
    fields = dict(target_system=sysid, target_component=1, command=cmd, confirmation=0,
                  **{f"param{i + 1}": v for i, v in enumerate(p)})
    ack = direct.send_command(MavlinkMessage("COMMAND_LONG", 0, 0, sysid, 1, json.dumps(fields)))
    return json.loads(ack.fields_json)["result"]


def scenario_data(system, tel):
    """Telemetry, parameters, mission transfer: what a ground station reads and writes."""
    attitudes = []
    tel.subscribe_attitude_euler(lambda a, _ud: attitudes.append(a))
    wait_for(lambda: len(attitudes) >= 10, 5.0)
    emit("attitude", len(attitudes) >= 10, value=dict(
        n=len(attitudes),
        last=[attitudes[-1].roll_deg, attitudes[-1].pitch_deg, attitudes[-1].yaw_deg]
        if attitudes else None))
    emit("connected", system.is_connected(), value=dict(
        autopilot=int(system.autopilot_type()), vehicle=int(system.vehicle_type())))
    param = Param(system)
    call("param_get_before", lambda: param.get_param_float("REF_WN"))
    call("param_set", lambda: str(param.set_param_float("REF_WN", 3.25)))
    call("param_get_after", lambda: param.get_param_float("REF_WN"))
    call("param_get_unknown", lambda: param.get_param_float("NO_SUCH_PAR"))
    call("param_all", lambda: len(param.get_all_params().float_params))
    raw = MissionRaw(system)
    call("mission_upload", lambda: str(raw.upload_mission(mission_items())))
    call("mission_download", lambda: [item_tuple(it) for it in raw.download_mission()])
    # Component metadata (COMPONENT_METADATA, then general.json and parameters.json by FTP).
    metadata = ComponentMetadata(system)
    available = []
    metadata.subscribe_metadata_available(lambda d, _ud: available.append(d))
    metadata.request_autopilot_component()
    wait_for(lambda: any(d.type == MetadataType.PARAMETER for d in available), METADATA_TIMEOUT_S)
    call("metadata_parameters", lambda: [
        p["name"] for p in json.loads(
            metadata.get_metadata(1, MetadataType.PARAMETER).json_metadata)["parameters"]])


def scenario_modes(system, tel):
    """Arming, MAVSDK's mode changes (PX4-encoded), offboard set-points, MISSION_START."""
    armed, attitudes, progress = [], [], []
    tel.subscribe_armed(lambda a, _ud: armed.append(a))
    tel.subscribe_attitude_euler(lambda a, _ud: attitudes.append(a))
    action, offboard, raw = Action(system), Offboard(system), MissionRaw(system)
    direct = MavlinkDirect(system)
    raw.subscribe_mission_progress(lambda p, _ud: progress.append((p.current, p.total)))
    call("mission_upload", lambda: str(raw.upload_mission(mission_items())))
    # The vehicle refuses ARM until it has seen 0.5 s at rest: retry as a user would.
    for _ in range(20):
        if call("arm", lambda: str(action.arm())) is not None:
            break
        time.sleep(0.25)
    emit("armed_seen", wait_for(lambda: armed and armed[-1], 3.0))
    time.sleep(1.0)  # the test's ground station sees HOLD armed meanwhile
    call("hold", lambda: str(action.hold()))
    time.sleep(1.5)  # and sees that hold() did not land it
    call("offboard_set_attitude", lambda: str(offboard.set_attitude(Attitude(10.0, 0.0, 20.0, 0.5))))
    call("offboard_start", lambda: str(offboard.start()))
    call("mission_start", lambda: str(raw.start_mission()))
    time.sleep(1.0)
    # What does work: the vehicle's own mode numbers sent through MAVSDK's MavlinkDirect.
    call("set_mode_track", lambda: command_long(direct, system.get_system_id(), MAV_CMD_DO_SET_MODE,
                                                1, TRACK))
    # Offboard attitude set-points (SET_ATTITUDE_TARGET) at 20 Hz for 3 s in TRACK:
    # elevation = roll 10°, travel = yaw 20°.
    n_sent = 0
    for _ in range(60):
        offboard.set_attitude(Attitude(10.0, 0.0, 20.0, 0.5))
        n_sent += 1
        time.sleep(0.05)
    last = attitudes[-1] if attitudes else None
    emit("offboard_flown", last is not None, value=dict(
        sent=n_sent, roll_deg=last.roll_deg if last else None, yaw_deg=last.yaw_deg if last else None))
    call("mission_start_command", lambda: command_long(direct, system.get_system_id(),
                                                       MAV_CMD_MISSION_START, 0, 0))
    time.sleep(1.0)
    # Jump to the last item (MAVSDK sends MISSION_SET_CURRENT); MISSION_CURRENT reports it.
    call("mission_set_current", lambda: str(raw.set_current_mission_item(2)))
    emit("mission_progress", wait_for(lambda: progress and progress[-1] == (2, 3), 3.0),
         value=progress[-4:])
    time.sleep(1.0)  # HEARTBEAT is 1 Hz: the test's ground station sees MISSION
    # The time before the request: `call` stamps a step when MAVSDK returns, after the ACK, and a
    # HEARTBEAT in LAND may reach the test's ground station before that.
    emit("land_sent", True)
    call("land", lambda: str(action.land()))
    time.sleep(2.0)  # and LAND
    call("disarm", lambda: str(action.disarm()))


SCENARIOS = dict(data=scenario_data, modes=scenario_modes)


def main():
    port, scenario = int(sys.argv[1]), SCENARIOS[sys.argv[2]]
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    emit("version", True, value=sdk.version())
    call("connect", lambda: str(sdk.add_any_connection(f"udpout://127.0.0.1:{port}")))
    system = sdk.first_autopilot(DISCOVERY_TIMEOUT_S)
    if system is None:
        emit("discovered", False, error=f"no autopilot within {DISCOVERY_TIMEOUT_S} s")
        sys.exit(2)
    emit("discovered", True, value=system.get_system_id())
    tel = Telemetry(system)
    scenario(system, tel)
    emit("done", True)
    sdk.destroy()


if __name__ == "__main__":
    main()
