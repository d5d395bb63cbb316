"""The vehicle flying a separate simulator process over the MAVLink HIL link
(`heli-sim serve` + `heli-vehicle run --plant hil:...`), with a pymavlink ground station:
set-point tracking and a mission at --speed 1 and max, over UDP and over a serial line
(a socat pseudo-terminal pair); each fault the simulator injects and the vehicle's reaction;
the simulator killed mid-flight.

Stated detection times (docs/hardware.md): a dead or stale link after --plant-timeout
(250 ms of wall time by default), an encoder dropout at the first sample without it, a
frozen encoder after 1 s of plant time, lost tracking after 2 s. The ground station must
hear the STATUSTEXT within DEAD_REPORT_S of wall time after a kill (timeout + a loaded
machine's margin).
"""

import math
import os
import signal
import subprocess
import time

import pytest
from conftest import REPO, free_udp_port, heartbeats, udp_port_bound
from pymavlink import mavutil
from vehicle_util import (HOLD, MISSION, STANDBY, TRACK, arm, attitude_item, command, connect,
                          mav, param_set, set_mode, track_for, upload, wait_mode, wait_msg,
                          wait_text)

SIM_BIN = REPO / "target" / "debug" / "heli-sim"
PLANT_COMPONENT_ID = 25
DEAD_REPORT_S = 2.0
BAUD = 921600
TRACK_ERROR_DEG = 1.0


class Sim:
    def __init__(self, proc, port, stderr_path, socat=None):
        self.proc, self.port, self.stderr_path, self.socat = proc, port, stderr_path, socat

    def kill(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=10)

    def output(self):
        return self.stderr_path.read_text(errors="replace")[-3000:]


@pytest.fixture
def hil(vehicle, tmp_path):
    """Factory: `hil(transport="udp"|"serial", speed="1", profile="paper", faults=())` starts
    `heli-sim serve` and a vehicle flying it; returns (Vehicle, Sim)."""
    assert SIM_BIN.is_file(), f"{SIM_BIN} missing: tests/run.sh builds it"
    sims = []

    def start(transport="udp", speed="1", profile="paper", faults=()):
        n = len(sims)
        err = tmp_path / f"sim{n}.stderr"
        socat = None
        port = None
        if transport == "udp":
            port = free_udp_port()
            link, plant = f"udpin:127.0.0.1:{port}", f"hil:udpout:127.0.0.1:{port}"
        else:
            a, b = tmp_path / f"sim{n}.tty", tmp_path / f"veh{n}.tty"
            socat = subprocess.Popen(
                ["socat", f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 10
            while not (a.exists() and b.exists()) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert a.exists() and b.exists(), "socat made no pty pair"
            link, plant = f"serial:{a}:{BAUD}", f"hil:serial:{b}:{BAUD}"
        args = [str(SIM_BIN), "serve", "--link", link, "--profile", profile]
        for f in faults:
            args += ["--fault", f]
        with open(err, "wb") as e:
            proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=e,
                                    stdin=subprocess.DEVNULL)
        sim = Sim(proc, port, err, socat)
        sims.append(sim)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and "serving" not in err.read_text(errors="replace"):
            assert proc.poll() is None, f"heli-sim exited\n{sim.output()}"
            time.sleep(0.05)
        if port is not None:
            assert udp_port_bound(port) is not False
        v = vehicle(speed=speed, extra=["--plant", plant, "--profile", profile])
        return v, sim

    yield start
    for s in sims:
        s.kill()
        if s.socat is not None and s.socat.poll() is None:
            s.socat.terminate()
            s.socat.wait(timeout=10)


def sim_param(sim, name, value):
    """PARAM_SET to the simulator's own link (UDP); its PARAM_VALUE."""
    c = mavutil.mavlink_connection(f"udpout:127.0.0.1:{sim.port}", source_system=255,
                                   source_component=191, dialect="ardupilotmega")
    try:
        c.mav.param_set_send(1, PLANT_COMPONENT_ID, name.encode(), float(value),
                             mav.MAV_PARAM_TYPE_REAL32)
        m = wait_msg(c, "PARAM_VALUE", timeout=3, cond=lambda m: m.param_id == name)
        assert m is not None, f"simulator did not answer PARAM_SET {name}\n{sim.output()}"
        assert abs(m.param_value - value) < 1e-6, m
        return m
    finally:
        c.close()


def hb_for(speed):
    return 0.5 if speed == "1" else 0.02


def no_gcs_failsafe(conn):
    # At --speed max the vehicle's 5 s GCS timeout is a few wall milliseconds, and its
    # streams (on the vehicle clock) would flood the ground station's socket buffer, where
    # the events a test waits for would be lost: keep ATTITUDE, HEARTBEAT and the events.
    # PARAM_SET is idempotent: resent when its PARAM_VALUE is lost in that flood, as ground
    # stations do (at most 3 tries).
    for name in ("FS_GCS_ACTION", "SR_DEBUG", "SR_ACTUATOR", "SR_ATT_TARGET"):
        assert any(param_set(conn, name, 0) is not None for _ in range(3)), name


def speed_factor(speed):
    return 1.0 if speed == "1" else 50.0


def fly_track(conn, speed, elevation=10.0, travel=30.0, seconds=10.0):
    arm(conn)
    assert set_mode(conn, TRACK).result == mav.MAV_RESULT_ACCEPTED
    return track_for(conn, elevation, travel, seconds, speed_factor(speed), timeout=60)


@pytest.mark.parametrize("transport,speed", [("udp", "1"), ("udp", "max"), ("serial", "1"),
                                             ("serial", "max")])
def test_setpoint_is_tracked_through_the_simulator_process(hil, transport, speed):
    v, sim = hil(transport=transport, speed=speed)
    conn = connect(v)
    with heartbeats(conn, hb_for(speed)):
        no_gcs_failsafe(conn)
        att = fly_track(conn, speed)
    assert att is not None, v.output()
    assert abs(math.degrees(att.roll) - 10.0) < TRACK_ERROR_DEG, math.degrees(att.roll)
    assert abs(math.degrees(att.yaw) - 30.0) < TRACK_ERROR_DEG, math.degrees(att.yaw)
    assert sim.proc.poll() is None, sim.output()


@pytest.mark.parametrize("transport,speed", [("udp", "1"), ("udp", "max"), ("serial", "1"),
                                             ("serial", "max")])
def test_mission_is_flown_through_the_simulator_process(hil, transport, speed):
    v, sim = hil(transport=transport, speed=speed)
    conn = connect(v)
    with heartbeats(conn, hb_for(speed)):
        no_gcs_failsafe(conn)
        ack = upload(conn, [attitude_item(0, 3.0, 5.0, 0.0), attitude_item(1, 6.0, 10.0, 30.0)])
        assert ack is not None and ack.type == mav.MAV_MISSION_ACCEPTED, ack
        arm(conn)
        r = command(conn, mav.MAV_CMD_MISSION_START, 0, 0)
        assert r is not None and r.result == mav.MAV_RESULT_ACCEPTED, r
        last = wait_msg(conn, "MISSION_ITEM_REACHED", timeout=30, cond=lambda m: m.seq == 1)
        assert last is not None, v.output()
        assert wait_text(conn, "mission complete", timeout=10) is not None, v.output()
        # Completed: HOLD at the last item's target.
        att = wait_msg(conn, "ATTITUDE", timeout=5)
        assert abs(math.degrees(att.roll) - 10.0) < TRACK_ERROR_DEG, math.degrees(att.roll)
        assert abs(math.degrees(att.yaw) - 30.0) < TRACK_ERROR_DEG, math.degrees(att.yaw)
        assert wait_mode(conn, HOLD, timeout=5, armed=True) is not None


def assert_rotors_off_and_reported(conn, v, fragment, within):
    t0 = time.monotonic()
    text = wait_text(conn, fragment, timeout=within)
    elapsed = time.monotonic() - t0
    assert text is not None, f"no STATUSTEXT with {fragment!r} within {within} s\n{v.output()}"
    assert text.severity == mav.MAV_SEVERITY_CRITICAL, text
    assert wait_mode(conn, STANDBY, timeout=5, armed=False) is not None, v.output()
    st = wait_msg(conn, "SYS_STATUS", timeout=5)
    motors = mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    assert st is not None and not (st.onboard_control_sensors_health & motors), st
    out = wait_msg(conn, "ACTUATOR_OUTPUT_STATUS", timeout=5,
                   cond=lambda m: m.actuator[0] == 0 and m.actuator[1] == 0)
    assert out is not None, "rotors still commanded"
    r = command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert r is not None and r.result != mav.MAV_RESULT_ACCEPTED, r
    return elapsed


@pytest.mark.parametrize("transport", ["udp", "serial"])
def test_killing_the_simulator_is_reported_within_the_stated_time(hil, transport):
    v, sim = hil(transport=transport, speed="1")
    conn = connect(v)
    with heartbeats(conn, 0.5):
        fly_track(conn, "1", seconds=3.0)
        sim.kill()
        elapsed = assert_rotors_off_and_reported(conn, v, "plant link dead", DEAD_REPORT_S)
    assert elapsed < DEAD_REPORT_S
    assert v.alive(), "the vehicle keeps serving its ground stations"


@pytest.mark.parametrize("name,value,fragment", [
    ("SIM_DROP", 4, "encoder dropout on travel"),
    ("SIM_STALE", 1, "plant data stale"),
    ("SIM_MUTE", 1, "plant link dead"),
    ("SIM_LAT_MS", 1000, "plant link dead"),
    ("SIM_LOSS", 1, "plant link dead"),
])
def test_link_and_encoder_faults_stop_thrust_and_are_reported(hil, name, value, fragment):
    v, sim = hil(speed="1")
    conn = connect(v)
    with heartbeats(conn, 0.5):
        fly_track(conn, "1", seconds=2.0)
        sim_param(sim, name, value)
        assert_rotors_off_and_reported(conn, v, fragment, DEAD_REPORT_S)


def test_a_frozen_travel_encoder_is_found_when_travel_must_move(hil):
    v, sim = hil(speed="1")
    conn = connect(v)
    with heartbeats(conn, 0.5):
        fly_track(conn, "1", seconds=2.0)
        sim_param(sim, "SIM_FREEZE", 4)
        # The reading says travel stays while the set-point asks for 60° more.
        track_for(conn, 10.0, 90.0, 0.5, 1.0)
        assert_rotors_off_and_reported(conn, v, "encoder frozen on travel", 3.0)


def test_a_rotor_that_loses_thrust_is_found_as_lost_tracking(hil):
    v, sim = hil(speed="1")
    conn = connect(v)
    with heartbeats(conn, 0.5):
        fly_track(conn, "1", seconds=2.0)
        sim_param(sim, "SIM_THR_F", 0)
        assert_rotors_off_and_reported(conn, v, "tracking lost", 5.0)


@pytest.mark.parametrize("faults", [["0:SIM_LOSS=0.2", "0:SIM_LAT_MS=2"], ["0:SIM_NOISE=0.002"]])
def test_a_lossy_slow_or_noisy_link_is_still_flown(hil, faults):
    v, sim = hil(speed="1", faults=faults)
    conn = connect(v)
    with heartbeats(conn, 0.5):
        att = fly_track(conn, "1", seconds=8.0)
    tol = 2.0 if any("NOISE" in f for f in faults) else TRACK_ERROR_DEG
    assert att is not None
    assert abs(math.degrees(att.roll) - 10.0) < tol, math.degrees(att.roll)
    assert abs(math.degrees(att.yaw) - 30.0) < tol, math.degrees(att.yaw)
    texts = [m.text for m in conn.__dict__.get("heli_texts", [])]
    assert not any("plant failure" in t for t in texts), texts


def test_the_rig_profile_lifts_off_its_table_through_the_link(hil):
    v, sim = hil(speed="max", profile="rig")
    conn = connect(v)
    with heartbeats(conn, 0.02):
        no_gcs_failsafe(conn)
        att = fly_track(conn, "max", elevation=10.0, travel=30.0, seconds=12.0)
    assert att is not None
    assert abs(math.degrees(att.roll) - 10.0) < 2.0, math.degrees(att.roll)
    texts = [m.text for m in conn.__dict__.get("heli_texts", [])]
    assert not any("plant failure" in t for t in texts), texts


def test_a_vehicle_without_a_plant_refuses_to_start(vehicle_bin, tmp_path):
    port = free_udp_port()
    r = subprocess.run([str(vehicle_bin), "run", "--plant", f"hil:udpout:127.0.0.1:{port}",
                        "--link", "udpin:127.0.0.1:0"], capture_output=True, timeout=30,
                       env={**os.environ, "RUST_LOG": "warn"})
    assert r.returncode != 0
    assert b"no plant answered" in r.stderr, r.stderr
    bad = subprocess.run([str(vehicle_bin), "run", "--plant", "hil:tcp:1:2"],
                         capture_output=True, timeout=30)
    assert bad.returncode == 2 and b"serial:PATH:BAUD" in bad.stderr, bad.stderr
