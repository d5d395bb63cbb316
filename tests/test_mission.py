"""Missions: upload (MISSION_INT and the legacy MISSION_ITEM), download, clear, execution on
the vehicle with MISSION_ITEM_REACHED, invalid items refused with the right result and the
old mission kept, and a mission that goes on while no ground station is listening."""

import math
import time

from conftest import drain, gcs, heartbeats, send_heartbeat
from vehicle_util import (HOLD, MISSION, arm, attitude_at, attitude_item, command, connect,
                          delay_item, download, hb_period, mav, set_mode, sim_time, upload,
                          wait_mode, wait_msg)


def test_upload_download_round_trip(vehicle):
    conn = connect(vehicle())
    items = [attitude_item(0, 2.0, 10.0, 0.0), delay_item(1, 1.0),
             attitude_item(2, 3.0, 5.0, 720.0)]
    ack = upload(conn, items)
    assert ack is not None and ack.type == mav.MAV_MISSION_ACCEPTED, ack
    got = download(conn)
    assert got is not None and len(got) == 3
    for sent, back in zip(items, got):
        assert (back.seq, back.command, back.frame) == (sent["seq"], sent["command"], sent["frame"])
        assert (back.param1, back.param2, back.param4) == (sent["p1"], sent["p2"], sent["p4"])
    cur = wait_msg(conn, "MISSION_CURRENT", timeout=3)
    assert cur.total == 3
    # Clear: nothing left.
    with conn.heli_lock:
        conn.mav.mission_clear_all_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)
    ack = wait_msg(conn, "MISSION_ACK", timeout=3)
    assert ack.type == mav.MAV_MISSION_ACCEPTED
    assert download(conn) == []


def test_legacy_items_are_accepted(vehicle):
    conn = connect(vehicle())
    ack = upload(conn, [attitude_item(0, 1.0, 0.0, 0.0), delay_item(1, 0.5)], legacy=True)
    assert ack is not None and ack.type == mav.MAV_MISSION_ACCEPTED
    with conn.heli_lock:
        conn.mav.mission_request_send(1, 1, 1, mav.MAV_MISSION_TYPE_MISSION)
    it = wait_msg(conn, "MISSION_ITEM", timeout=3, cond=lambda m: m.seq == 1)
    assert it is not None and it.command == 93


def test_invalid_items_are_refused_and_the_old_mission_kept(vehicle):
    conn = connect(vehicle())
    good = [attitude_item(0, 2.0, 10.0, 90.0)]
    assert upload(conn, good).type == mav.MAV_MISSION_ACCEPTED
    cases = [
        (attitude_item(0, 2.0, 80.0, 0.0), mav.MAV_MISSION_INVALID_PARAM2),  # above envelope
        (attitude_item(0, 0.0, 5.0, 0.0), mav.MAV_MISSION_INVALID_PARAM1),  # no hold time
        (attitude_item(0, float("nan"), 5.0, 0.0), mav.MAV_MISSION_INVALID_PARAM1),
        (attitude_item(0, 2.0, 5.0, float("inf")), mav.MAV_MISSION_INVALID_PARAM4),
        (dict(attitude_item(0, 2.0, 5.0, 0.0), command=mav.MAV_CMD_NAV_WAYPOINT),
         mav.MAV_MISSION_UNSUPPORTED),
        (dict(attitude_item(0, 2.0, 5.0, 0.0), frame=mav.MAV_FRAME_BODY_FRD),
         mav.MAV_MISSION_UNSUPPORTED_FRAME),
        # A MAV_CMD no dialect knows: refused at once, not left to time out.
        (dict(attitude_item(0, 2.0, 5.0, 0.0), command=60123), mav.MAV_MISSION_UNSUPPORTED),
    ]
    for bad, result in cases:
        ack = upload(conn, [attitude_item(0, 1.0, 0.0, 0.0), dict(bad, seq=1)])
        assert ack is not None and ack.type == result, (bad, ack)
    got = download(conn)
    assert len(got) == 1 and got[0].param4 == 90.0, "old mission kept"


def test_mission_runs_with_items_reached_and_ends_in_hold(vehicle):
    speed = 5
    conn = connect(vehicle(speed=str(speed)))
    items = [attitude_item(0, 3.0, 10.0, 0.0), delay_item(1, 1.0),
             attitude_item(2, 4.0, 5.0, 45.0)]
    assert upload(conn, items).type == mav.MAV_MISSION_ACCEPTED
    with heartbeats(conn, hb_period(speed)):
        arm(conn)
        assert command(conn, mav.MAV_CMD_MISSION_START, 0, 0).result == mav.MAV_RESULT_ACCEPTED
        assert wait_mode(conn, MISSION, armed=True) is not None
        reached = []
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and len(reached) < 3:
            m = wait_msg(conn, "MISSION_ITEM_REACHED", timeout=max(0.0, deadline - time.monotonic()))
            if m is None:
                break
            reached.append((m.seq, time.monotonic()))
        assert [s for s, _ in reached] == [0, 1, 2]
        assert wait_mode(conn, HOLD, armed=True, timeout=5) is not None
        att = wait_msg(conn, "ATTITUDE", timeout=3)
    assert abs(math.degrees(att.roll) - 5.0) < 1.5 and abs(math.degrees(att.yaw) - 45.0) < 3.0


def test_the_mission_goes_on_without_a_ground_station(vehicle):
    speed = 10
    v = vehicle(speed=str(speed))
    conn = connect(v)
    assert upload(conn, [attitude_item(0, 8.0, 8.0, 0.0), attitude_item(1, 8.0, 2.0, 30.0)]) \
        .type == mav.MAV_MISSION_ACCEPTED
    send_heartbeat(conn)
    arm(conn)
    assert set_mode(conn, MISSION).result == mav.MAV_RESULT_ACCEPTED
    gone_at = sim_time(conn)
    conn.close()  # the ground station goes away: no heartbeats, nobody listening
    # A silent observer (it never sends HEARTBEAT, so the vehicle hears no ground station)
    # waits 25 simulated seconds: longer than the failsafe timeout and the mission.
    observer = gcs(v.port, source_system=251)
    with observer.heli_lock:
        observer.mav.param_request_read_send(1, 1, b"REF_WN", -1)
    assert attitude_at(observer, gone_at + 25.0, timeout=25.0 / speed + 15) is not None
    observer.close()
    conn2 = connect(v)
    cur = wait_msg(conn2, "MISSION_CURRENT", timeout=5)
    assert cur.mission_state == mav.MISSION_STATE_COMPLETE, cur
    assert wait_mode(conn2, HOLD, armed=True) is not None
    msgs = drain(conn2, 0.3)
    att = [m for m in msgs if m.get_type() == "ATTITUDE"][-1]
    assert abs(math.degrees(att.yaw) - 30.0) < 3.0
