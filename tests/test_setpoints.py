"""Setpoints: SET_ATTITUDE_TARGET (quaternion: roll = elevation, yaw = travel) tracked through
the reference filter, judged on ATTITUDE; ATTITUDE_TARGET echoes the references; travel past
±180° is followed on the nearest turn and reported unwrapped."""

import math

from conftest import drain, heartbeats
from vehicle_util import (HOLD, TRACK, arm, connect, flying, mav, send_setpoint, set_mode,
                          track_for, wait_msg, wait_text)

# Stated tracking requirement: within 1 degree on elevation and travel 10 simulated seconds
# after a step setpoint of (10°, 30°) from rest at (0°, 0°), on the paper profile.
TRACK_ERROR_DEG = 1.0
TRACK_TIME_S = 10.0


def test_step_setpoint_is_tracked(vehicle):
    speed = 5
    conn = connect(vehicle(speed=str(speed)))
    with flying(conn, speed, TRACK):
        att = track_for(conn, 10.0, 30.0, TRACK_TIME_S, speed)
        target = wait_msg(conn, "ATTITUDE_TARGET", timeout=3)
        values = {}
        for m in drain(conn, 0.5):
            if m.get_type() == "NAMED_VALUE_FLOAT":
                values[m.name] = m.value
    assert att is not None
    assert abs(math.degrees(att.roll) - 10.0) < TRACK_ERROR_DEG, math.degrees(att.roll)
    assert abs(math.degrees(att.yaw) - 30.0) < TRACK_ERROR_DEG, math.degrees(att.yaw)
    # The reference in use, as a quaternion: roll ≈ 10°, yaw ≈ 30° by now.
    w, x, y, z = target.q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    assert abs(math.degrees(roll) - 10.0) < 0.5 and abs(math.degrees(yaw) - 30.0) < 0.5
    for name in ("TRAVEL", "TRAV_TGT", "ERR_E", "ERR_P", "ERR_T", "ZETA_E", "ZETA_C"):
        assert name in values, f"NAMED_VALUE_FLOAT {name} missing: {sorted(values)}"
    assert abs(math.degrees(values["TRAV_TGT"]) - 30.0) < 0.01
    assert values["ZETA_E"] > 0 and values["ZETA_C"] > 0
    rotors = wait_msg(conn, "ACTUATOR_OUTPUT_STATUS", timeout=3)
    assert rotors.active == 2 and rotors.actuator[0] > 0 and rotors.actuator[1] > 0


def test_travel_goes_round_on_the_nearest_turn(vehicle):
    speed = 10
    conn = connect(vehicle(speed=str(speed)))
    with flying(conn, speed, TRACK):
        # 0 → 120 → 240 → 360 (sent as 0): nearest-turn travel keeps going, past 2π.
        for yaw in (120.0, 240.0, 0.0):
            track_for(conn, 0.0, yaw, 6.0, speed)
        values = {}
        for m in drain(conn, 0.5):
            if m.get_type() == "NAMED_VALUE_FLOAT":
                values[m.name] = m.value
    assert abs(math.degrees(values["TRAV_TGT"]) - 360.0) < 0.01
    assert abs(math.degrees(values["TRAVEL"]) - 360.0) < 5.0, math.degrees(values["TRAVEL"])


def test_setpoints_outside_track_or_envelope_change_nothing(vehicle):
    conn = connect(vehicle())
    with heartbeats(conn):
        arm(conn)
        send_setpoint(conn, 10.0, 30.0)
        assert wait_text(conn, "needs TRACK") is not None
        set_mode(conn, TRACK)
        send_setpoint(conn, 60.0, 0.0)  # above the 35° envelope
        assert wait_text(conn, "setpoint refused: elevation") is not None
        send_setpoint(conn, 10.0, 30.0, target_system=99)  # not for us
        send_setpoint(conn, 10.0, 30.0, mask=128 | 64 | 7)  # attitude ignored
        values = {}
        for m in drain(conn, 1.0):
            if m.get_type() == "NAMED_VALUE_FLOAT":
                values[m.name] = m.value
        assert abs(values["TRAV_TGT"]) < 1e-6, "travel target unchanged"
        assert wait_msg(conn, "HEARTBEAT", cond=lambda m: m.custom_mode == TRACK) is not None
        assert set_mode(conn, HOLD).result == mav.MAV_RESULT_ACCEPTED
