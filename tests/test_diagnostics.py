"""Diagnostics of the vehicle: the tracing subscriber on stderr (`--log-level`, RUST_LOG)."""

import os
import socket
import subprocess
import time
from pathlib import Path

import proc_util
from conftest import heartbeats, send_heartbeat
from vehicle_util import command, connect, mav, wait_msg, wait_text

CORRUPT = "garbage [[[\n"


def stderr_after_start(vehicle):
    """The vehicle's stderr once it has been heard (its start-up output precedes its first
    HEARTBEAT) and stopped."""
    connect(vehicle).close()
    vehicle.stop()
    return Path(vehicle.stderr_path).read_text(errors="replace")


def corrupt_params(tmp_path, name):
    p = tmp_path / name
    p.write_text(CORRUPT)
    return p


def test_corrupt_params_file_is_a_warning_on_stderr_by_default(vehicle, tmp_path):
    v = vehicle(params=corrupt_params(tmp_path, "a.toml"))
    err = stderr_after_start(v)
    warn = [line for line in err.splitlines() if " WARN " in line and "corrupt" in line]
    assert warn, err
    # Logs captured to a file carry no colour escapes.
    assert "\x1b[" not in err, err
    # The operator's start-up line stays plain and first-class.
    assert any(line.startswith("heli-vehicle: system 1 on udpin:") for line in err.splitlines()), err


def test_log_level_error_silences_warnings(vehicle, tmp_path):
    v = vehicle(params=corrupt_params(tmp_path, "b.toml"), extra=["--log-level", "error"])
    err = stderr_after_start(v)
    assert "corrupt" not in err, err
    assert "heli-vehicle: system 1 on udpin:" in err, err


def run_briefly(vehicle_bin, params, rust_log, tmp_path):
    """Start the vehicle with RUST_LOG=`rust_log`, stop it (SIGTERM) once its start-up line
    is on stderr (everything logged while starting precedes it), and return its stderr."""
    err_path = tmp_path / f"stderr-{rust_log.replace('=', '_')}.txt"
    args = [str(vehicle_bin), "run", "--link", "udpin:127.0.0.1:0", "--params", str(params)]
    with open(err_path, "w") as err:
        p = subprocess.Popen(args, env={"PATH": os.environ.get("PATH", "/usr/bin:/bin"),
                                        "RUST_LOG": rust_log},
                             stdout=subprocess.DEVNULL, stderr=err)
        try:
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and "system 1 on" not in err_path.read_text():
                assert p.poll() is None, err_path.read_text()
                time.sleep(0.05)
        finally:
            p.terminate()
            p.wait(timeout=30)
    return err_path.read_text(errors="replace")


def test_rust_log_is_honoured_and_a_bad_one_is_reported(vehicle_bin, run_supported, tmp_path):
    params = corrupt_params(tmp_path, "c.toml")
    quiet = run_briefly(vehicle_bin, params, "error", tmp_path)
    assert "corrupt" not in quiet and "system 1 on" in quiet, quiet
    bad = run_briefly(vehicle_bin, params, "heli=notalevel", tmp_path)
    assert "RUST_LOG" in bad and "ignored" in bad, bad
    assert "corrupt" in bad, bad  # fell back to the default level, not to silence


# SYS_STATUS health bits (MAV_SYS_STATUS_SENSOR_*).
MOTOR_OUTPUTS = 0x8000
LOGGING = 0x1000000


def test_sys_status_drop_rate_counts_garbage_from_the_real_link_counters(vehicle):
    v = vehicle()
    conn = connect(v)
    ss = wait_msg(conn, "SYS_STATUS", timeout=3)
    assert ss is not None and ss.drop_rate_comm == 0 and ss.errors_comm == 0
    # 30 junk datagrams (not MAVLink at all) and 30 truncated frames, with our heartbeats
    # as the good traffic: the drop rate must show it within the 5 s window.
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    frame = conn.mav.heartbeat_encode(6, 8, 0, 0, 0).pack(conn.mav)
    for _ in range(30):
        junk.sendto(b"\x00hello, not mavlink", ("127.0.0.1", v.port))
        junk.sendto(frame[:-3], ("127.0.0.1", v.port))
        send_heartbeat(conn)
    junk.close()
    ss = wait_msg(conn, "SYS_STATUS", timeout=3, cond=lambda m: m.errors_comm >= 60)
    assert ss is not None, v.output()
    assert 1000 <= ss.drop_rate_comm <= 10000, ss.drop_rate_comm
    # No faults of the loop, the plant or the log: those health bits stay set.
    assert ss.onboard_control_sensors_health & MOTOR_OUTPUTS
    assert ss.errors_count2 == 0 and ss.errors_count3 == 0


def test_tlog_write_failure_is_told_to_the_ground_station(vehicle):
    # /dev/full: the open works, every write fails (a full disk). Faster clock = more
    # telemetry, so the 64 KiB log buffer reaches the device within seconds.
    v = vehicle(speed="10", extra=["--log", "/dev/full"])
    conn = connect(v)
    with heartbeats(conn, period=0.2):
        text = wait_text(conn, "tlog write failed", timeout=30)
        assert text is not None, v.output()
        assert text.severity == mav.MAV_SEVERITY_ERROR
        ss = wait_msg(conn, "SYS_STATUS", timeout=3)
    assert ss is not None
    assert ss.onboard_control_sensors_present & LOGGING
    assert not ss.onboard_control_sensors_health & LOGGING
    assert v.alive(), "a failed log must not stop the vehicle"


def test_unusable_parameter_file_is_reminded_to_a_late_ground_station(vehicle, tmp_path):
    v = vehicle(speed="10", params=corrupt_params(tmp_path, "late.toml"))
    time.sleep(0.5)  # the start-up text has gone to nobody
    conn = connect(v)
    with heartbeats(conn, period=0.2):
        # Reminded every 30 s of vehicle time: 3 s at --speed 10.
        text = wait_text(conn, "parameter file unusable", timeout=10)
    assert text is not None, v.output()
    assert text.severity == mav.MAV_SEVERITY_ERROR


# The default streams (ATTITUDE, ATTITUDE_TARGET, ACTUATOR_OUTPUT_STATUS, DEBUG_FLOAT_ARRAY,
# NAMED_VALUE_FLOAT, SYSTEM_TIME, MISSION_CURRENT, CURRENT_MODE): off for one ground station.
STREAMS = [30, 83, 375, 350, 251, 2, 42, 436]


def test_param_set_flood_every_set_is_answered_or_counted_as_dropped(vehicle):
    """Issue 10: at 5000-8000 PARAM_SET/s some sets were neither answered nor reported. Every
    set must be answered with PARAM_VALUE or counted in SYS_STATUS errors_comm (the kernel's
    drops at the vehicle's full socket, SO_RXQ_OVFL), and the vehicle's count must be the
    kernel's (/proc/net/udp). This client's own socket is large and hears nothing but the
    replies, SYS_STATUS and HEARTBEAT, and its kernel drops are checked too: they were the
    unexplained part (docs/reliability.md)."""
    v = vehicle()
    conn = connect(v)
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
    for mid in STREAMS:
        ack = command(conn, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mid, -1)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED, (mid, ack)
    ss = wait_msg(conn, "SYS_STATUS", timeout=3)
    assert ss is not None
    reported0, me = ss.errors_comm, conn.port.getsockname()[1]
    kernel0, mine0 = proc_util.udp_socket(v.port), proc_util.udp_socket(me)
    assert kernel0 is not None and mine0 is not None, "no /proc/net/udp"
    n = 3000  # as fast as this process sends: far beyond what the debug vehicle reads
    for i in range(n):
        conn.mav.param_set_send(1, 1, b"REF_WN", 2.0 + (i % 100) * 0.01, 9)
    answered, reported, beats = 0, 0, 0
    deadline, beat = time.monotonic() + 20, 0.0
    for _ in range(1_000_000):
        if time.monotonic() >= deadline or answered + reported >= n:
            break
        # The kernel's drop count reaches the vehicle with its next datagram that gets in.
        if time.monotonic() >= beat:
            send_heartbeat(conn)
            beat, beats = time.monotonic() + 0.5, beats + 1
        m = conn.recv_match(type=["PARAM_VALUE", "SYS_STATUS"], blocking=True, timeout=0.2)
        if m is not None and m.get_type() == "PARAM_VALUE":
            answered += 1
        elif m is not None:
            reported = m.errors_comm - reported0
    kernel, mine = proc_util.udp_socket(v.port), proc_util.udp_socket(me)
    dropped_at_vehicle, dropped_here = kernel[1] - kernel0[1], mine[1] - mine0[1]
    figures = (f"sent {n}, answered {answered}, reported dropped {reported}, kernel dropped "
               f"{dropped_at_vehicle} at the vehicle and {dropped_here} here, {beats} heartbeats")
    print(figures)
    assert dropped_here == 0, figures
    assert dropped_at_vehicle > 0, f"the flood did not overflow the vehicle's socket: {figures}"
    # The vehicle reports exactly what its kernel dropped, and that may include some of our
    # heartbeats (never answered): every set is answered or reported, nothing else.
    assert reported == dropped_at_vehicle, figures
    assert n <= answered + reported <= n + beats, figures
