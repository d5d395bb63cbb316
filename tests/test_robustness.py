"""Bad input while flying: NaN / infinite / zero-norm setpoints, misaddressed setpoints,
NaN command parameters, unknown commands and NaN parameter sets are refused and change
nothing; the helicopter keeps tracking throughout."""

import math

from conftest import drain
from vehicle_util import (TRACK, command, connect, flying, mav, param_get, param_set,
                          send_setpoint, track_for, wait_text)


def test_garbage_setpoints_and_commands_while_tracking(vehicle):
    speed = 5
    v = vehicle(speed=str(speed))
    conn = connect(v)
    with flying(conn, speed, TRACK):
        before = track_for(conn, 8.0, 20.0, 8.0, speed)
        assert abs(math.degrees(before.roll) - 8.0) < 1.5
        nan = float("nan")
        inf = float("inf")
        for _ in range(20):
            send_setpoint(conn, 0, 0, q=[nan, 0.0, 0.0, 0.0])
            send_setpoint(conn, 0, 0, q=[inf, inf, 0.0, 0.0])
            send_setpoint(conn, 0, 0, q=[0.0, 0.0, 0.0, 0.0])
            send_setpoint(conn, 0, 0, rates=(nan, nan, nan), mask=64)
            send_setpoint(conn, -20.0, 100.0, target_system=42)
        assert wait_text(conn, "setpoint refused") is not None
        # Commands with NaN parameters and unknown ids: answered, nothing changes.
        for cmd, params in ((mav.MAV_CMD_COMPONENT_ARM_DISARM, (nan,)),
                            (mav.MAV_CMD_DO_SET_MODE, (nan, nan)),
                            (mav.MAV_CMD_MISSION_START, (nan,)),
                            (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (nan, nan))):
            ack = command(conn, cmd, *params)
            assert ack is not None and ack.result == mav.MAV_RESULT_DENIED, (cmd, ack)
        for cmd in (31999, 45678, 65535):
            ack = command(conn, cmd, nan, inf)
            assert ack is not None and ack.result == mav.MAV_RESULT_UNSUPPORTED, cmd
        k = param_get(conn, "IT2_E_K").param_value
        assert param_set(conn, "IT2_E_K", nan).param_value == k
        after = track_for(conn, 8.0, 20.0, 4.0, speed)
        msgs = drain(conn, 0.5)
    assert v.alive()
    assert abs(math.degrees(after.roll) - 8.0) < 1.5, math.degrees(after.roll)
    assert abs(math.degrees(after.yaw) - 20.0) < 1.5, math.degrees(after.yaw)
    hb = [m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1][-1]
    assert hb.custom_mode == TRACK and hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert all(math.isfinite(m.roll) for m in msgs if m.get_type() == "ATTITUDE")
