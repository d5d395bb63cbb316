"""The parameter protocol over the one parameter table: list, read, set, refusals, live
controller switch, persistence across a restart, and a corrupt parameter file."""

import math
import time

from conftest import drain
from vehicle_util import (TRACK, connect, flying, mav, param_get, param_set, track_for, wait_msg,
                          wait_text)


def list_all(conn, timeout=10.0):
    with conn.heli_lock:
        conn.mav.param_request_list_send(1, 1)
    got = {}
    count = None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and (count is None or len(got) < count):
        m = wait_msg(conn, "PARAM_VALUE", timeout=max(0.0, deadline - time.monotonic()))
        if m is None:
            break
        count = m.param_count
        got[m.param_index] = m
    return count, got


def test_list_is_complete_real32_and_indexed(vehicle):
    conn = connect(vehicle())
    count, got = list_all(conn)
    assert count is not None and count > 50
    assert sorted(got) == list(range(count)), "every index exactly once"
    names = [got[i].param_id for i in range(count)]
    assert len(set(names)) == count
    assert all(len(n) <= 16 for n in names)
    assert all(m.param_type == mav.MAV_PARAM_TYPE_REAL32 for m in got.values())
    for expected in ("CTRL_TYPE", "IT2_E_K", "REF_WN", "FS_GCS_TIMEOUT", "FS_GCS_ACTION",
                     "SR_ATTITUDE"):
        assert expected in names
    # Read by index gives the same as the list.
    i = names.index("REF_WN")
    with conn.heli_lock:
        conn.mav.param_request_read_send(1, 1, b"", i)
    m = wait_msg(conn, "PARAM_VALUE", timeout=3, cond=lambda m: m.param_index == i)
    assert m.param_id == "REF_WN" and m.param_value == got[i].param_value


def test_set_read_back_and_refusals(vehicle):
    conn = connect(vehicle())
    assert param_get(conn, "REF_WN").param_value == 5.0
    assert param_set(conn, "REF_WN", 3.5).param_value == 3.5
    assert param_get(conn, "REF_WN").param_value == 3.5
    for bad in (float("nan"), float("inf"), 1e9, -2.0):
        reply = param_set(conn, "REF_WN", bad)
        assert reply is not None and reply.param_value == 3.5, f"{bad}: unchanged value echoed"
        text = wait_text(conn, "REF_WN", timeout=3)
        assert text is not None and "refused" in text.text, bad
        time.sleep(0.05)
    # Whole numbers only for the controller; choices only for the failsafe action.
    assert param_set(conn, "CTRL_TYPE", 0.5).param_value == 0.0
    assert param_set(conn, "FS_GCS_ACTION", 2).param_value == 1.0
    # An unknown name gets a STATUSTEXT and no PARAM_VALUE.
    with conn.heli_lock:
        conn.mav.param_set_send(1, 1, b"NO_SUCH_PARAM", 1.0, mav.MAV_PARAM_TYPE_REAL32)
    assert wait_text(conn, "unknown parameter NO_SUCH_PARAM", timeout=3) is not None


def test_values_persist_across_a_restart(vehicle):
    v = vehicle()
    conn = connect(v)
    assert param_set(conn, "IT2_E_K", 12.5).param_value == 12.5
    assert param_set(conn, "SR_ATTITUDE", 25).param_value == 25
    conn.close()
    assert v.stop() == 0, v.output()
    text = v.params.read_text()
    assert "IT2_E_K = 12.5" in text
    v2 = vehicle(params=v.params)
    conn2 = connect(v2)
    assert param_get(conn2, "IT2_E_K").param_value == 12.5
    assert param_get(conn2, "SR_ATTITUDE").param_value == 25


def test_a_corrupt_file_is_reported_and_kept(vehicle, tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("this is [[[ not a parameter file\n")
    v = vehicle(params=p)
    conn = connect(v)
    assert param_get(conn, "REF_WN").param_value == 5.0, "defaults in use"
    # A set still works in memory but must not overwrite the corrupt file.
    assert param_set(conn, "REF_WN", 2.0).param_value == 2.0
    conn.close()
    assert v.stop() == 0
    assert p.read_text() == "this is [[[ not a parameter file\n"
    assert "corrupt" in v.output()


def test_controller_switches_live_while_flying(vehicle):
    speed = 5
    v = vehicle(speed=str(speed))
    conn = connect(v)
    with flying(conn, speed, TRACK):
        before = track_for(conn, 5.0, 0.0, 8.0, speed)
        assert param_set(conn, "CTRL_TYPE", 2).param_value == 2.0  # pid
        after = track_for(conn, 5.0, 0.0, 3.0, speed)
        msgs = drain(conn, 0.5)
    for m in (before, after):
        assert m is not None and abs(math.degrees(m.roll) - 5.0) < 1.5, m
    assert all(math.isfinite(m.roll) for m in msgs if m.get_type() == "ATTITUDE")
