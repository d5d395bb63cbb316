"""Ground-station helpers for the vehicle-behaviour tests (identity, params, commands,
setpoints, intervals, missions, failsafe, robustness). Every wait is bounded in time and in
messages read; every send goes through the connection's lock (heartbeat threads share it).

Mode numbers (HEARTBEAT custom_mode): STANDBY 0, HOLD 1, TRACK 2, MISSION 3, LAND 4.
"""

import contextlib
import math
import time

from attitude import quat  # noqa: F401 (tests import it from here)
from conftest import gcs, heartbeats, send_heartbeat, wait_heartbeat
from pymavlink import mavutil

mav = mavutil.mavlink

STANDBY, HOLD, TRACK, MISSION, LAND = 0, 1, 2, 3, 4
FORCE_DISARM = 21196
NAV_ATTITUDE_TIME = 42703
NAV_DELAY = 93
MAV_FRAME_MISSION = 2
# SET_ATTITUDE_TARGET type_mask: ignore body rates (1|2|4) and throttle (64).
ATTITUDE_ONLY = 1 | 2 | 4 | 64


def wait_msg(conn, msg_type, timeout=5.0, cond=None, max_messages=100_000):
    """Like conftest.wait_msg, but every STATUSTEXT read on the way is kept for
    `wait_text` (the vehicle sends its reason before the ACK or PARAM_VALUE it explains)."""
    types = [msg_type] if isinstance(msg_type, str) else list(msg_type)
    texts = conn.__dict__.setdefault("heli_texts", [])
    deadline = time.monotonic() + timeout
    for _ in range(max_messages):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return None
        msg = conn.recv_match(blocking=True, timeout=remaining)
        if msg is None:
            return None
        if msg.get_type() == "STATUSTEXT":
            texts.append(msg)
        if msg.get_type() in types and (cond is None or cond(msg)):
            return msg
    return None


def connect(vehicle, **kw):
    """A ground station that has heard the vehicle's heartbeat."""
    conn = gcs(vehicle.port, **kw)
    assert wait_heartbeat(conn, timeout=10) is not None, f"no heartbeat\n{vehicle.output()}"
    return conn


def hb_period(speed):
    """Wall-clock heartbeat period giving at least 2 heartbeats per simulated second."""
    return min(0.5, 0.5 / float(speed))


def command(conn, cmd, *params, confirmation=0, target_system=1, target_component=1, timeout=3.0):
    """Send COMMAND_LONG `cmd` and return its COMMAND_ACK (or None within `timeout`)."""
    p = list(params) + [0.0] * (7 - len(params))
    with conn.heli_lock:
        conn.mav.command_long_send(target_system, target_component, cmd, confirmation, *p)
    return wait_msg(conn, "COMMAND_ACK", timeout=timeout, cond=lambda m: m.command == cmd)


def accepted(ack):
    return ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED


def arm(conn, attempts=20):
    """ARM, retrying while TEMPORARILY_REJECTED (the vehicle wants 0.5 s of rest first)."""
    ack = None
    for _ in range(attempts):
        ack = command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if ack is None or ack.result != mav.MAV_RESULT_TEMPORARILY_REJECTED:
            break
        time.sleep(0.1)
    assert accepted(ack), f"arm: {ack}"


def set_mode(conn, mode):
    return command(conn, mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)


@contextlib.contextmanager
def flying(conn, speed, mode):
    """While the block runs: heartbeats as often as `speed` needs (hb_period), the vehicle
    armed and in `mode` (the switch accepted)."""
    with heartbeats(conn, hb_period(speed)):
        arm(conn)
        ack = set_mode(conn, mode)
        assert accepted(ack), f"mode {mode}: {ack}"
        yield


def wait_mode(conn, mode, timeout=5.0, armed=None):
    """The first vehicle HEARTBEAT in `mode` (and armed state, if given)."""

    def ok(m):
        if m.get_srcSystem() != 1 or m.custom_mode != mode:
            return False
        is_armed = bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        return armed is None or is_armed == armed

    return wait_msg(conn, "HEARTBEAT", timeout=timeout, cond=ok)


def send_setpoint(conn, elevation_deg, travel_deg, q=None, mask=ATTITUDE_ONLY, target_system=1,
                  rates=(0.0, 0.0, 0.0)):
    """SET_ATTITUDE_TARGET: elevation = roll, travel = yaw (degrees)."""
    if q is None:
        q = quat(math.radians(elevation_deg), 0.0, math.radians(travel_deg))
    with conn.heli_lock:
        conn.mav.set_attitude_target_send(0, target_system, 1, mask, q, *rates, 0.0)


def sim_time(conn, timeout=3.0):
    """Vehicle time (s) from the next ATTITUDE."""
    m = wait_msg(conn, "ATTITUDE", timeout=timeout)
    assert m is not None, "no ATTITUDE"
    return m.time_boot_ms / 1000.0


def attitude_at(conn, t_sim, timeout=60.0):
    """The first ATTITUDE at vehicle time ≥ `t_sim` s."""
    return wait_msg(conn, "ATTITUDE", timeout=timeout, cond=lambda m: m.time_boot_ms >= t_sim * 1000)


def track_for(conn, elevation_deg, travel_deg, sim_seconds, speed, timeout=60.0):
    """Stream a setpoint (10 per simulated second, with heartbeats) for `sim_seconds` of
    vehicle time; returns the last ATTITUDE read."""
    start = sim_time(conn)
    last = None
    deadline = time.monotonic() + timeout
    period = 0.1 / float(speed)
    next_send = 0.0
    while time.monotonic() < deadline:
        now = time.monotonic()
        if now >= next_send:
            send_heartbeat(conn)
            send_setpoint(conn, elevation_deg, travel_deg)
            next_send = now + period
        m = conn.recv_match(type="ATTITUDE", blocking=True, timeout=period)
        if m is not None:
            last = m
            if m.time_boot_ms / 1000.0 >= start + sim_seconds:
                return m
    return last


def statustexts(msgs):
    return [m.text for m in msgs if m.get_type() == "STATUSTEXT"]


def wait_text(conn, fragment, timeout=5.0):
    """The first STATUSTEXT containing `fragment`, already read or arriving within
    `timeout`; it is consumed."""
    texts = conn.__dict__.setdefault("heli_texts", [])
    for i, m in enumerate(texts):
        if fragment in m.text:
            del texts[i]
            return m
    m = wait_msg(conn, "STATUSTEXT", timeout=timeout, cond=lambda m: fragment in m.text)
    if m is not None:
        texts.remove(m)
    return m


def param_set(conn, name, value):
    with conn.heli_lock:
        conn.mav.param_set_send(1, 1, name.encode(), float(value), mav.MAV_PARAM_TYPE_REAL32)
    return wait_msg(conn, "PARAM_VALUE", timeout=3.0, cond=lambda m: m.param_id == name)


def param_get(conn, name):
    with conn.heli_lock:
        conn.mav.param_request_read_send(1, 1, name.encode(), -1)
    return wait_msg(conn, "PARAM_VALUE", timeout=3.0, cond=lambda m: m.param_id == name)


def attitude_item(seq, hold_s, elevation_deg, travel_deg):
    """A MISSION_ITEM_INT for NAV_ATTITUDE_TIME."""
    return dict(seq=seq, frame=MAV_FRAME_MISSION, command=NAV_ATTITUDE_TIME, p1=hold_s,
                p2=elevation_deg, p3=0.0, p4=travel_deg)


def delay_item(seq, seconds):
    return dict(seq=seq, frame=MAV_FRAME_MISSION, command=NAV_DELAY, p1=seconds, p2=0.0,
                p3=0.0, p4=0.0)


def send_item(conn, it, legacy=False):
    args = (1, 1, it["seq"], it["frame"], it["command"], 0, 1, it["p1"], it["p2"], it["p3"],
            it["p4"], 0, 0, 0.0)
    with conn.heli_lock:
        if legacy:
            conn.mav.mission_item_send(*args, mav.MAV_MISSION_TYPE_MISSION)
        else:
            conn.mav.mission_item_int_send(*args, mav.MAV_MISSION_TYPE_MISSION)


def upload(conn, items, legacy=False, timeout=10.0):
    """Upload `items` the way a ground station does; returns the MISSION_ACK (or None)."""
    with conn.heli_lock:
        conn.mav.mission_count_send(1, 1, len(items), mav.MAV_MISSION_TYPE_MISSION)
    deadline = time.monotonic() + timeout
    for _ in range(10 * len(items) + 10):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return None
        m = wait_msg(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                     timeout=remaining)
        if m is None or m.get_type() == "MISSION_ACK":
            return m
        send_item(conn, items[m.seq], legacy=legacy)
    return None


def download(conn, timeout=10.0):
    """The stored mission as MISSION_ITEM_INT messages (None on a protocol failure)."""
    with conn.heli_lock:
        conn.mav.mission_request_list_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)
    count = wait_msg(conn, "MISSION_COUNT", timeout=timeout)
    if count is None:
        return None
    items = []
    for seq in range(count.count):
        with conn.heli_lock:
            conn.mav.mission_request_int_send(1, 1, seq, mav.MAV_MISSION_TYPE_MISSION)
        it = wait_msg(conn, "MISSION_ITEM_INT", timeout=timeout, cond=lambda m, s=seq: m.seq == s)
        if it is None:
            return None
        items.append(it)
    with conn.heli_lock:
        conn.mav.mission_ack_send(1, 1, mav.MAV_MISSION_ACCEPTED, mav.MAV_MISSION_TYPE_MISSION)
    return items
