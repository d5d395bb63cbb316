"""The catalogue of bad inputs (issue 10): more than 40 malformed, out-of-range or misdirected
inputs thrown at one armed vehicle tracking a target in TRACK, each with its expected reply
(or the silence the protocol prescribes), and after each a check that the vehicle lost nothing:
still armed in TRACK, ATTITUDE still at its rate on the vehicle clock, still on its target,
the parameter set before still in force, the stored mission still there.

One vehicle for the whole catalogue (its state carries over, which is the point: nothing may
accumulate); every failure is collected and reported together."""

import math
import struct
import time

from conftest import heartbeats
from pymavlink.dialects.v20 import ardupilotmega as v2
from vehicle_util import (
    arm,
    attitude_item,
    command,
    connect,
    mav,
    param_get,
    param_set,
    quat,
    send_setpoint,
    set_mode,
    upload,
    wait_msg,
)

TARGET_ELEV, TARGET_TRAVEL = 10.0, 20.0  # degrees
WINDOW_S = 0.7  # wall seconds of replies collected per case (speed 1)
IGNORE_ATT = 128
UNKNOWN_CMD = 60123


def collect(conn, seconds):
    out, deadline = [], time.monotonic() + seconds
    for _ in range(100_000):
        left = deadline - time.monotonic()
        if left <= 0:
            break
        m = conn.recv_match(blocking=True, timeout=left)
        if m is not None:
            out.append(m)
    return out


def of(msgs, kind):
    return [m for m in msgs if m.get_type() == kind]


# ---- expectations: each returns None when satisfied, else what went wrong


def ack(cmd, result):
    def check(msgs):
        acks = [m for m in of(msgs, "COMMAND_ACK") if m.command == cmd]
        if len(acks) != 1 or acks[0].result != result:
            return f"want one COMMAND_ACK({cmd}, {result}), got {[(a.command, a.result) for a in acks]}"
    return check


def no_reply(msgs):
    replies = [m.get_type() for m in msgs
               if m.get_type() in ("COMMAND_ACK", "PARAM_VALUE", "MISSION_ACK", "MISSION_COUNT",
                                   "MISSION_ITEM_INT", "MISSION_REQUEST_INT", "TIMESYNC")]
    if replies:
        return f"want no reply, got {replies}"


def param_value(name, value):
    def check(msgs):
        pv = [m for m in of(msgs, "PARAM_VALUE") if m.param_id == name]
        if len(pv) != 1 or abs(pv[0].param_value - value) > 1e-6:
            return f"want one PARAM_VALUE {name}={value}, got {[m.param_value for m in pv]}"
    return check


def text_no_value(msgs):
    if of(msgs, "PARAM_VALUE"):
        return "want no PARAM_VALUE"
    if not of(msgs, "STATUSTEXT"):
        return "want a STATUSTEXT saying why"


def mission_ack(result, mission_type=None):
    def check(msgs):
        acks = of(msgs, "MISSION_ACK")
        if len(acks) != 1 or acks[0].type != result or (
                mission_type is not None and acks[0].mission_type != mission_type):
            return f"want MISSION_ACK {result}/{mission_type}, got {[(a.type, a.mission_type) for a in acks]}"
    return check


def refused_setpoint(msgs):
    if not any("setpoint refused" in t.text for t in of(msgs, "STATUSTEXT")):
        return "want a STATUSTEXT 'setpoint refused'"


def both(*checks):
    def check(msgs):
        for c in checks:
            why = c(msgs)
            if why:
                return why
    return check


# ---- raw frames


def raw(conn, msg, mutate=None, src=255):
    """Bytes of `msg` packed by a fresh packer from system `src`, optionally mutated."""
    p = v2.MAVLink(None, srcSystem=src, srcComponent=190)
    b = bytearray(msg.pack(p))
    if mutate:
        b = mutate(b)
    conn.write(bytes(b))


def arm_msg():
    return v2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)


def bad_crc(b):
    b[-1] ^= 0xFF
    return b


def oversized(b):
    """COMMAND_LONG with 10 bytes more than the message, CRC made valid."""
    payload = bytes(b[10:10 + b[1]]).ljust(33, b"\0") + b"\x07" * 10
    hdr = bytes([0xFD, len(payload)]) + bytes(b[2:10])
    crc = v2.x25crc(hdr[1:] + payload)
    crc.accumulate(struct.pack("B", 152))
    return bytearray(hdr + payload + struct.pack("<H", crc.crc))


def v1_short(_b):
    """A MAVLink 1 COMMAND_LONG ARM with 2 bytes missing, CRC valid."""
    payload = struct.pack("<7fHBBB", 1, 0, 0, 0, 0, 0, 0, 400, 1, 1, 0)[:31]
    hdr = bytes([0xFE, len(payload), 0, 255, 190, 76])
    crc = v2.x25crc(hdr[1:] + payload)
    crc.accumulate(struct.pack("B", 152))
    return bytearray(hdr + payload + struct.pack("<H", crc.crc))


def setpoint_q(q, mask=0b0100_0111, thrust=0.0, target_system=1):
    def send(conn):
        conn.mav.set_attitude_target_send(0, target_system, 1, mask, q, 0, 0, 0, thrust)
    return send


def catalogue():
    c = mav
    cl = lambda cmd, *p: (lambda conn: command_send(conn, cmd, *p))  # noqa: E731
    ci = lambda cmd: (lambda conn: conn.mav.command_int_send(1, 1, 2, cmd, 0, 0, 0, 0, 0, 0, 0, 0, 0))  # noqa: E731
    D, U = c.MAV_RESULT_DENIED, c.MAV_RESULT_UNSUPPORTED
    return [
        ("junk bytes", lambda conn: conn.write(b"\x00\x01garbage\xfd\x03"), no_reply),
        ("lone STX bytes", lambda conn: conn.write(b"\xfd" * 40 + b"\xfe" * 40), no_reply),
        ("truncated frame", lambda conn: raw(conn, arm_msg(), lambda b: b[:12]), no_reply),
        ("bad CRC ARM", lambda conn: raw(conn, arm_msg(), bad_crc), no_reply),
        ("unknown message id", lambda conn: conn.write(bytes([0xFD, 1, 0, 0, 0, 255, 190, 0xCD, 0xAB, 0x0F, 0, 0, 0])), no_reply),
        ("oversized ARM payload", lambda conn: raw(conn, arm_msg(), oversized), no_reply),
        ("short MAVLink 1 ARM", lambda conn: raw(conn, arm_msg(), v1_short), no_reply),
        ("ARM from system 0", lambda conn: raw(conn, arm_msg(), src=0), no_reply),
        ("unknown MAV_CMD", cl(UNKNOWN_CMD), ack(UNKNOWN_CMD, U)),
        ("unknown MAV_CMD in COMMAND_INT", ci(UNKNOWN_CMD), ack(UNKNOWN_CMD, U)),
        ("ARM param1 NaN", cl(400, float("nan")), ack(400, D)),
        ("ARM param1 2", cl(400, 2), ack(400, D)),
        ("DISARM in TRACK without force", cl(400, 0), ack(400, D)),
        ("DO_SET_MODE unknown mode 42", cl(176, 1, 42), ack(176, D)),
        ("DO_SET_MODE PX4 AUTO/LOITER (4, 4)", cl(176, 1, 4, 4), ack(176, D)),
        ("DO_SET_MODE without CUSTOM_MODE_ENABLED", cl(176, 0, 1), ack(176, D)),
        ("DO_SET_MODE mode NaN", cl(176, 1, float("nan")), ack(176, D)),
        ("DO_SET_MODE STANDBY while armed", cl(176, 1, 0), ack(176, D)),
        ("DO_SET_STANDARD_MODE 3", cl(262, 3), ack(262, D)),
        ("SET_MESSAGE_INTERVAL HEARTBEAT off", cl(511, 0, -1), ack(511, D)),
        ("SET_MESSAGE_INTERVAL ATTITUDE NaN", cl(511, 30, float("nan")), ack(511, D)),
        ("SET_MESSAGE_INTERVAL ATTITUDE -5", cl(511, 30, -5), ack(511, D)),
        ("SET_MESSAGE_INTERVAL non-stream 22", cl(511, 22, 1000), ack(511, D)),
        ("SET_MESSAGE_INTERVAL id -3", cl(511, -3, 1000), ack(511, D)),
        ("REQUEST_MESSAGE AVAILABLE_MODES index NaN", cl(512, 435, float("nan")), ack(512, D)),
        ("REQUEST_MESSAGE AVAILABLE_MODES index -1", cl(512, 435, -1), ack(512, D)),
        ("REQUEST_MESSAGE AVAILABLE_MODES index 6", cl(512, 435, 6), ack(512, D)),
        ("REQUEST_MESSAGE unknown id 9999", cl(512, 9999), ack(512, D)),
        ("MISSION_START item 99", cl(300, 99), ack(300, D)),
        ("DO_SET_MISSION_CURRENT 99", cl(224, 99), ack(224, D)),
        ("PREFLIGHT_STORAGE reset while armed", cl(245, 2), ack(245, D)),
        ("PREFLIGHT_STORAGE action 7", cl(245, 7), ack(245, D)),
        ("GET_HOME_POSITION", cl(410), ack(410, U)),
        ("ARM for another system", lambda conn: command_send(conn, 400, 0, 21196, target_system=9), no_reply),
        ("legacy SET_MODE mode 99", lambda conn: conn.mav.set_mode_send(1, 1, 99), ack(11, D)),
        ("PARAM_SET NaN", lambda conn: conn.mav.param_set_send(1, 1, b"REF_WN", float("nan"), 9), param_value("REF_WN", 3.0)),
        ("PARAM_SET +inf", lambda conn: conn.mav.param_set_send(1, 1, b"REF_WN", float("inf"), 9), param_value("REF_WN", 3.0)),
        ("PARAM_SET out of range", lambda conn: conn.mav.param_set_send(1, 1, b"REF_WN", 1e9, 9), param_value("REF_WN", 3.0)),
        ("PARAM_SET param_type 200", lambda conn: conn.mav.param_set_send(1, 1, b"REF_WN", 2.0, 200), param_value("REF_WN", 3.0)),
        ("PARAM_SET param_type 0", lambda conn: conn.mav.param_set_send(1, 1, b"REF_WN", 2.0, 0), param_value("REF_WN", 3.0)),
        ("PARAM_SET unknown name", lambda conn: conn.mav.param_set_send(1, 1, b"NO_SUCH_PARAM", 1.0, 9), text_no_value),
        ("PARAM_SET name of 16 0xFF bytes", lambda conn: conn.mav.param_set_send(1, 1, b"\xff" * 16, 1.0, 9), no_reply),
        ("PARAM_REQUEST_READ index 9999", lambda conn: conn.mav.param_request_read_send(1, 1, b"", 9999), text_no_value),
        ("PARAM_REQUEST_READ unknown name", lambda conn: conn.mav.param_request_read_send(1, 1, b"ZZZ", -1), text_no_value),
        ("setpoint NaN quaternion", setpoint_q([float("nan")] * 4), refused_setpoint),
        ("setpoint zero quaternion", setpoint_q([0, 0, 0, 0]), refused_setpoint),
        ("setpoint elevation 80 deg", setpoint_q(quat(math.radians(80), 0, 0)), refused_setpoint),
        ("setpoint NaN thrust not ignored", setpoint_q(quat(0.1, 0, 0), mask=0b0000_0111, thrust=float("nan")), refused_setpoint),
        ("setpoint for another system", setpoint_q(quat(0.3, 0, 0), target_system=9), no_reply),
        ("setpoint with attitude ignored", setpoint_q(quat(0.3, 0, 0), mask=0b0100_0111 | IGNORE_ATT), no_reply),
        ("MISSION_COUNT 1000 items", lambda conn: conn.mav.mission_count_send(1, 1, 1000, 0), mission_ack(c.MAV_MISSION_NO_SPACE)),
        ("MISSION_COUNT mission_type 200", lambda conn: conn.mav.mission_count_send(1, 1, 2, 200), mission_ack(c.MAV_MISSION_UNSUPPORTED, 200)),
        ("MISSION_COUNT FENCE 3", lambda conn: conn.mav.mission_count_send(1, 1, 3, 1), mission_ack(c.MAV_MISSION_UNSUPPORTED, 1)),
        ("MISSION_REQUEST_LIST mission_type 7", lambda conn: conn.mav.mission_request_list_send(1, 1, 7), mission_ack(c.MAV_MISSION_UNSUPPORTED, 7)),
        ("MISSION_CLEAR_ALL mission_type 3", lambda conn: conn.mav.mission_clear_all_send(1, 1, 3), mission_ack(c.MAV_MISSION_UNSUPPORTED, 3)),
        ("MISSION_REQUEST_INT seq 99", lambda conn: conn.mav.mission_request_int_send(1, 1, 99, 0), mission_ack(c.MAV_MISSION_INVALID_SEQUENCE)),
        ("MISSION_ITEM_INT with no upload", lambda conn: conn.mav.mission_item_int_send(1, 1, 0, 2, 42703, 0, 1, 1, 5, 0, 0, 0, 0, 0, 0), no_reply),
        ("FENCE item with no upload", lambda conn: conn.mav.mission_item_int_send(1, 1, 0, 2, 42703, 0, 1, 1, 5, 0, 0, 0, 0, 0, 1), mission_ack(c.MAV_MISSION_UNSUPPORTED, 1)),
        ("upload with elevation 89 deg", bad_upload, mission_ack(c.MAV_MISSION_INVALID_PARAM2)),
        ("SETUP_SIGNING while armed", lambda conn: conn.mav.setup_signing_send(1, 1, [7] * 32, 0), both(no_reply, lambda m: None if of(m, "STATUSTEXT") else "want a STATUSTEXT")),
        ("TIMESYNC reply (tc1 != 0)", lambda conn: conn.mav.timesync_send(5, 7), no_reply),
        ("HEARTBEAT with garbage type", lambda conn: conn.mav.heartbeat_send(250, 250, 255, 0xFFFFFFFF, 255), no_reply),
    ]


def command_send(conn, cmd, *p, target_system=1):
    params = list(p) + [0.0] * (7 - len(p))
    conn.mav.command_long_send(target_system, 1, cmd, 0, *params)


def bad_upload(conn):
    conn.mav.mission_count_send(1, 1, 1, 0)
    req = wait_msg(conn, "MISSION_REQUEST_INT", timeout=2)
    if req is not None:
        conn.mav.mission_item_int_send(1, 1, 0, 2, 42703, 0, 1, 2.0, 89.0, 0, 0, 0, 0, 0, 0)


def invariants(conn, msgs):
    """What must not have changed; None or what did."""
    hbs = [m for m in of(msgs, "HEARTBEAT") if m.get_srcSystem() == 1]
    if hbs and (hbs[-1].custom_mode != 2 or not hbs[-1].base_mode & 128):
        return f"mode/arming changed: custom_mode {hbs[-1].custom_mode}, base_mode {hbs[-1].base_mode}"
    att = of(msgs, "ATTITUDE")
    if len(att) < 2:
        return f"ATTITUDE stopped ({len(att)} in {WINDOW_S} s)"
    span = (att[-1].time_boot_ms - att[0].time_boot_ms) / 1000.0
    if len(att) - 1 < 0.8 * 20 * span:
        return f"ATTITUDE below rate: {len(att) - 1} in {span:.2f} s of vehicle time"
    if abs(math.degrees(att[-1].roll) - TARGET_ELEV) > 3.0:
        return f"off target: elevation {math.degrees(att[-1].roll):.1f} deg"
    tgt = [m for m in of(msgs, "NAMED_VALUE_FLOAT") if m.name == "TRAV_TGT"]
    if tgt and abs(math.degrees(tgt[-1].value) - TARGET_TRAVEL) > 0.1:
        return f"travel target moved to {math.degrees(tgt[-1].value):.1f} deg"
    p = param_get(conn, "REF_WN")
    if p is None or abs(p.param_value - 3.0) > 1e-6:
        return f"REF_WN changed: {p and p.param_value}"
    conn.mav.mission_request_list_send(1, 1, 0)
    count = wait_msg(conn, "MISSION_COUNT", timeout=2)
    if count is None or count.count != 1:
        return f"mission lost: {count and count.count}"


def test_catalogue_of_bad_inputs_loses_nothing(vehicle):
    cases = catalogue()
    assert len(cases) >= 40
    v = vehicle()
    conn = connect(v)
    failures = []
    with heartbeats(conn, 0.3):
        arm(conn)
        assert param_set(conn, "REF_WN", 3.0) is not None
        ack_ = upload(conn, [attitude_item(0, 5.0, 5.0, 0.0)])
        assert ack_ is not None and ack_.type == mav.MAV_MISSION_ACCEPTED
        assert set_mode(conn, 2).result == mav.MAV_RESULT_ACCEPTED
        deadline = time.monotonic() + 30
        settled = None
        while time.monotonic() < deadline and settled is None:
            send_setpoint(conn, TARGET_ELEV, TARGET_TRAVEL)
            settled = wait_msg(conn, "ATTITUDE", timeout=0.5, cond=lambda m: abs(
                math.degrees(m.roll) - TARGET_ELEV) < 1.0 and abs(math.degrees(m.yaw) - TARGET_TRAVEL) < 1.0)
        assert settled is not None, "never reached the target before the catalogue"
        collect(conn, 1.2)  # let the reference filter settle and the queue drain
        for name, send, expect in cases:
            with conn.heli_lock:
                send(conn)
            msgs = collect(conn, WINDOW_S)
            why = expect(msgs) or invariants(conn, msgs)
            if why:
                failures.append(f"{name}: {why}")
        assert v.alive(), v.output()
    assert not failures, f"{len(failures)} of {len(cases)} cases failed:\n" + "\n".join(failures)
