"""Identity: what a ground station learns on connecting (HEARTBEAT, AUTOPILOT_VERSION,
PROTOCOL_VERSION, AVAILABLE_MODES/CURRENT_MODE, SYS_STATUS, SYSTEM_TIME, TIMESYNC)."""

import socket

from conftest import drain
from vehicle_util import STANDBY, command, connect, mav, wait_msg


def test_heartbeat_says_helicopter_generic_autopilot_standby(vehicle):
    v = vehicle()
    conn = connect(v)
    hb = wait_msg(conn, "HEARTBEAT", cond=lambda m: m.get_srcSystem() == 1)
    assert hb.get_srcComponent() == 1
    assert hb.type == mav.MAV_TYPE_HELICOPTER
    assert hb.autopilot == mav.MAV_AUTOPILOT_GENERIC
    assert hb.base_mode == mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, "custom mode, disarmed"
    assert hb.custom_mode == STANDBY
    assert hb.system_status == mav.MAV_STATE_STANDBY
    assert hb.mavlink_version == 3


def test_heartbeat_is_one_hertz_on_the_vehicle_clock(vehicle):
    v = vehicle(speed="5")
    conn = connect(v)
    msgs = drain(conn, 3.0)  # 15 simulated seconds
    times = [m.time_boot_ms for m in msgs if m.get_type() == "ATTITUDE"]
    beats = [m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1]
    span = (times[-1] - times[0]) / 1000.0
    assert span > 10.0
    # One per simulated second: ±1 for the ends of the window.
    assert abs(len(beats) - span) <= 1.5, (len(beats), span)


def test_autopilot_version_and_capabilities_on_request(vehicle):
    conn = connect(vehicle())
    ack = command(conn, mav.MAV_CMD_REQUEST_MESSAGE, 148)
    assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    av = wait_msg(conn, "AUTOPILOT_VERSION", timeout=3)
    assert av is not None
    for cap in (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2, mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET,
                mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST):
        assert av.capabilities & cap, f"capability {cap} missing from {av.capabilities:#x}"
    # The older request command works too.
    ack = command(conn, mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    assert wait_msg(conn, "AUTOPILOT_VERSION", timeout=3) is not None


def decode_with(dialect_module, msg):
    """Re-decode a message pymavlink's ardupilotmega dialect did not know (UNKNOWN_<id>)
    with another dialect module; None if that fails (e.g. a CRC mismatch)."""
    parser = dialect_module.MAVLink(None)
    parser.robust_parsing = True
    try:
        out = parser.parse_buffer(msg.get_msgbuf())
    except Exception:  # noqa: BLE001 - any decode failure is a test failure below
        return None
    return out[0] if out else None


def test_protocol_version_and_modes(vehicle):
    from pymavlink.dialects.v20 import all as all_dialect

    conn = connect(vehicle())
    # pymavlink 2.4.50 has dropped PROTOCOL_VERSION (300, deprecated) from its dialects, and
    # has AVAILABLE_MODES/CURRENT_MODE (435/436) only in development/all: read them raw.
    assert command(conn, mav.MAV_CMD_REQUEST_MESSAGE, 300).result == mav.MAV_RESULT_ACCEPTED
    pv = wait_msg(conn, "UNKNOWN_300", timeout=3)
    assert pv is not None
    payload = bytes(pv.get_msgbuf()[10:-2])
    assert int.from_bytes(payload[0:2], "little") == 200, "MAVLink 2"
    assert command(conn, mav.MAV_CMD_REQUEST_MESSAGE, 435, 0).result == mav.MAV_RESULT_ACCEPTED
    modes = {}
    for _ in range(5):
        raw = wait_msg(conn, "UNKNOWN_435", timeout=3)
        assert raw is not None
        m = decode_with(all_dialect, raw)
        assert m is not None, "AVAILABLE_MODES did not decode with the all dialect"
        modes[m.custom_mode] = m.mode_name
        assert m.number_modes == 5
    assert modes == {0: "STANDBY", 1: "HOLD", 2: "TRACK", 3: "MISSION", 4: "LAND"}
    raw = wait_msg(conn, "UNKNOWN_436", timeout=5)
    assert raw is not None
    cm = decode_with(all_dialect, raw)
    assert cm is not None and cm.custom_mode == STANDBY
    # A message it cannot send is refused, not ignored.
    assert command(conn, mav.MAV_CMD_REQUEST_MESSAGE, 9999).result == mav.MAV_RESULT_DENIED


def test_status_time_and_timesync(vehicle):
    conn = connect(vehicle())
    ss = wait_msg(conn, "SYS_STATUS", timeout=3)
    assert ss is not None and ss.battery_remaining == -1
    st = wait_msg(conn, "SYSTEM_TIME", timeout=3)
    assert st is not None and st.time_boot_ms > 0
    with conn.heli_lock:
        conn.mav.timesync_send(0, 123456789)
    ts = wait_msg(conn, "TIMESYNC", timeout=3, cond=lambda m: m.ts1 == 123456789)
    assert ts is not None
    att = wait_msg(conn, "ATTITUDE", timeout=3)
    # tc1 is the vehicle clock in ns: close to ATTITUDE's time_boot_ms.
    assert abs(ts.tc1 / 1e6 - att.time_boot_ms) < 2000


def test_speed_max_still_serves_ground_stations(vehicle):
    v = vehicle(speed="max")
    conn = connect(v)
    # At lockstep speed the telemetry outruns a Python reader: a large receive buffer, and the
    # request retried as a ground station retries a command (confirmation + 1), because the
    # ACK can be dropped by this client's own full socket buffer (seen once in CI).
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
    t0 = wait_msg(conn, "SYSTEM_TIME", timeout=5)
    ack = None
    for attempt in range(5):
        ack = command(conn, mav.MAV_CMD_REQUEST_MESSAGE, 148, confirmation=attempt, timeout=2)
        if ack is not None:
            break
    assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    t1 = wait_msg(conn, "SYSTEM_TIME", timeout=5, cond=lambda m: m.time_boot_ms > t0.time_boot_ms)
    assert t1 is not None


def test_sigint_stops_cleanly_and_saves_parameters(vehicle):
    import signal

    v = vehicle()
    conn = connect(v)
    with conn.heli_lock:
        conn.mav.param_set_send(1, 1, b"REF_WN", 4.0, mav.MAV_PARAM_TYPE_REAL32)
    assert wait_msg(conn, "PARAM_VALUE", timeout=3, cond=lambda m: m.param_id == "REF_WN")
    v.proc.send_signal(signal.SIGINT)
    assert v.proc.wait(timeout=10) == 0, v.output()
    assert "REF_WN = 4.0" in v.params.read_text()
