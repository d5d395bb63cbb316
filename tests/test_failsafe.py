"""Failsafe on ground-station heartbeat loss, on the vehicle clock: TRACK switches to
FS_GCS_ACTION after FS_GCS_TIMEOUT simulated seconds, the same at --speed 1 and --speed 20;
MISSION carries on. The test's heartbeats keep 1 per simulated second at either speed."""

import pytest
from conftest import heartbeats
from vehicle_util import (HOLD, LAND, MISSION, STANDBY, TRACK, arm, attitude_item, connect,
                          attitude_at, flying, hb_period, mav, param_set, set_mode, sim_time,
                          upload, wait_mode, wait_msg, wait_text)

TIMEOUT_S = 3.0  # FS_GCS_TIMEOUT set by the tests, simulated seconds


@pytest.mark.parametrize("speed", [1, 20])
def test_heartbeat_loss_in_track_holds_after_the_timeout(vehicle, speed):
    conn = connect(vehicle(speed=str(speed)))
    assert param_set(conn, "FS_GCS_TIMEOUT", TIMEOUT_S).param_value == TIMEOUT_S
    with flying(conn, speed, TRACK):
        # Heartbeats keep TRACK for twice the timeout.
        start = sim_time(conn)
        assert attitude_at(conn, start + 2 * TIMEOUT_S, timeout=2 * TIMEOUT_S / speed + 10)
        assert wait_mode(conn, TRACK, armed=True, timeout=2) is not None
    lost_at = sim_time(conn)  # heartbeats stopped just before this
    text = wait_text(conn, "failsafe", timeout=10.0 / speed + 5)
    assert text is not None
    fired_at = sim_time(conn)
    assert wait_mode(conn, HOLD, armed=True, timeout=3) is not None
    elapsed = fired_at - lost_at
    # Fired after the timeout (less one heartbeat period) and not much later.
    assert TIMEOUT_S - 1.0 <= elapsed <= TIMEOUT_S + 1.5, f"fired {elapsed:.2f} s after loss"
    hb = wait_msg(conn, "HEARTBEAT", timeout=3, cond=lambda m: m.get_srcSystem() == 1)
    assert hb.system_status == mav.MAV_STATE_CRITICAL


def test_heartbeat_loss_can_land(vehicle):
    speed = 20
    conn = connect(vehicle(speed=str(speed)))
    param_set(conn, "FS_GCS_TIMEOUT", TIMEOUT_S)
    assert param_set(conn, "FS_GCS_ACTION", 4).param_value == 4
    with flying(conn, speed, TRACK):
        # One simulated second of TRACK with heartbeats (waited on the vehicle clock).
        assert attitude_at(conn, sim_time(conn) + 1.0, timeout=10)
    assert wait_mode(conn, LAND, armed=True, timeout=5) is not None
    assert wait_mode(conn, STANDBY, armed=False, timeout=10) is not None


def test_mission_continues_without_heartbeats(vehicle):
    speed = 20
    conn = connect(vehicle(speed=str(speed)))
    param_set(conn, "FS_GCS_TIMEOUT", TIMEOUT_S)
    assert upload(conn, [attitude_item(0, 20.0, 5.0, 0.0)]).type == mav.MAV_MISSION_ACCEPTED
    with heartbeats(conn, hb_period(speed)):
        arm(conn)
        assert set_mode(conn, MISSION).result == mav.MAV_RESULT_ACCEPTED
    start = sim_time(conn)
    while sim_time(conn) < start + 3 * TIMEOUT_S:
        pass
    assert wait_mode(conn, MISSION, armed=True, timeout=2) is not None, "still flying the mission"
