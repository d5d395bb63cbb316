"""Hostile and malformed inputs of issue 10, over the wire against the real `heli-vehicle run`:
each test is named after the problem it pins and checks the protocol-correct answer (or
silence) and that nothing else changed. The state-machine side of every item is unit-tested in
vehicle/src/mav/hostile_tests.rs; here are the cases only visible on the wire (raw frames,
signing, many sockets, the real plant)."""

import socket
import subprocess
import threading
import time

from conftest import GCS_COMPONENT_ID, free_udp_port, gcs, heartbeats, send_heartbeat, wait_heartbeat, wait_msg
from pymavlink.dialects.v20 import ardupilotmega as v2
from vehicle_util import (
    arm,
    command,
    connect,
    hb_period,
    mav,
    param_get,
    send_setpoint,
    set_mode,
    wait_mode,
)

KEY = "6b3f1c0e9a4d2b7f8e5a1c3d9b0f4e2a7c6d5b8a9e0f1d2c3b4a5968778695a4"
SIGNING_EPOCH = 1420070400
DAY = 24 * 3600 * 100_000  # signing-timestamp units (10 µs)


def packer(source_system, key_hex=None, link_id=1, timestamp=None):
    """A pymavlink packer for raw sockets, signing when `key_hex` is given."""
    m = v2.MAVLink(None, srcSystem=source_system, srcComponent=GCS_COMPONENT_ID)
    if key_hex:
        m.signing.secret_key = bytes.fromhex(key_hex)
        m.signing.sign_outgoing = True
        m.signing.link_id = link_id
        m.signing.timestamp = timestamp or int((time.time() - SIGNING_EPOCH) * 100_000)
    return m


def raw_socket():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    return s


def received_anything(s, timeout):
    s.settimeout(timeout)
    try:
        s.recvfrom(4096)
        return True
    except socket.timeout:
        return False


def attitude_count_over(conn, vehicle_ms, timeout=30.0):
    """ATTITUDE messages received while `vehicle_ms` of vehicle time pass (time_boot_ms)."""
    first = wait_msg(conn, "ATTITUDE", timeout=5)
    assert first is not None
    n, deadline = 1, time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = wait_msg(conn, "ATTITUDE", timeout=2)
        assert m is not None, "ATTITUDE stopped"
        if m.time_boot_ms - first.time_boot_ms >= vehicle_ms:
            return n
        n += 1
    raise AssertionError("vehicle time did not advance")


def test_forty_heartbeating_sockets_keep_the_first_gcs_at_rate(vehicle):
    """Item 3: 40 sockets heartbeating at 1 Hz; the first GCS keeps its 20 Hz ATTITUDE, the
    late ones are refused (get nothing) instead of churning the table."""
    v = vehicle()
    first = connect(v)
    p = packer(200)
    frame = bytes(p.heartbeat_encode(6, 8, 0, 0, 4).pack(p))
    socks = [raw_socket() for _ in range(40)]
    stop = threading.Event()
    spoke_twice = threading.Event()

    def crowd():
        for rounds in range(1, 61):  # bounded: at most 60 s
            for s in socks:
                s.sendto(frame, ("127.0.0.1", v.port))
            if rounds == 2:
                spoke_twice.set()
            if stop.wait(1.0):
                return

    t = threading.Thread(target=crowd, daemon=True)
    with heartbeats(first, 0.5):
        t.start()
        try:
            assert spoke_twice.wait(30), "the crowd thread did not run"
            drain_until = time.monotonic() + 1.0
            while time.monotonic() < drain_until and first.recv_match(blocking=True, timeout=0.1):
                pass
            got = attitude_count_over(first, 4000)
            assert got >= 76, f"first GCS got {got} ATTITUDE in 4 s of vehicle time (20 Hz: 80)"
            for s in socks:  # throw away what they got so far
                s.setblocking(False)
                try:
                    while s.recvfrom(4096):
                        pass
                except BlockingIOError:
                    pass
            assert received_anything(socks[0], 2.0), "an admitted socket is served"
            assert not received_anything(socks[-1], 1.5), "the 41st peer must be refused"
        finally:
            stop.set()
            t.join(timeout=5)
    for s in socks:
        s.close()


def test_signed_frame_a_day_ahead_does_not_lock_out_new_streams(vehicle):
    """Item 10: one correctly signed frame stamped a day ahead used to make the vehicle refuse
    every new signed stream until restart."""
    v = vehicle(signing_key=KEY)
    now = int((time.time() - SIGNING_EPOCH) * 100_000)
    future = packer(250, KEY, link_id=5, timestamp=now + DAY)
    s = raw_socket()
    unknown = future.command_long_encode(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
    s.sendto(bytes(unknown.pack(future)), ("127.0.0.1", v.port))
    assert not received_anything(s, 1.0), "a frame a day ahead must be refused"
    # A new ground station (new system id, new link id) must still be served.
    late = gcs(v.port, source_system=245, signing_key=KEY, link_id=2)
    assert wait_heartbeat(late, timeout=5) is not None, "new signed stream locked out\n" + v.output()
    ack = command(late, mav.MAV_CMD_REQUEST_MESSAGE, 148)
    assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED


def test_unsigned_heartbeats_do_not_hold_off_the_failsafe(vehicle):
    """Item 2: under signing, a stranger's unsigned GCS heartbeats must not count."""
    speed = 5
    v = vehicle(speed=str(speed), signing_key=KEY)
    conn = gcs(v.port, signing_key=KEY)
    assert wait_heartbeat(conn) is not None
    with heartbeats(conn, hb_period(speed)):
        arm(conn)
        ack = set_mode(conn, 2)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    stranger = raw_socket()
    p = packer(200)
    hb = bytes(p.heartbeat_encode(6, 8, 0, 0, 4).pack(p))
    deadline = time.monotonic() + 8.0  # 40 s of vehicle time; FS_GCS_TIMEOUT is 5 s
    held = None
    while time.monotonic() < deadline:
        stranger.sendto(hb, ("127.0.0.1", v.port))
        m = wait_msg(conn, "HEARTBEAT", timeout=0.1, cond=lambda m: m.get_srcSystem() == 1)
        if m is not None and m.custom_mode == 1:
            held = m
            break
    assert held is not None, "the failsafe never fired while a stranger sent unsigned heartbeats"


def test_param_set_with_an_undefined_param_type_gets_a_param_value(vehicle):
    """Item 7: PARAM_SET with param_type 0, 11, 200 or 255 used to get no reply at all."""
    v = vehicle()
    conn = connect(v)
    before = param_get(conn, "REF_WN").param_value
    for t in (0, 11, 200, 255):
        conn.mav.param_set_send(1, 1, b"REF_WN", 2.5, t)
        m = wait_msg(conn, "PARAM_VALUE", timeout=3, cond=lambda m: m.param_id == "REF_WN")
        assert m is not None, f"no PARAM_VALUE for param_type {t}"
        assert abs(m.param_value - before) < 1e-6, f"param_type {t} changed the value"


def test_mission_requests_with_an_undefined_mission_type_get_a_mission_ack(vehicle):
    """Item 7: MISSION_COUNT / REQUEST_LIST / CLEAR_ALL with mission_type 3, 7 or 200."""
    v = vehicle()
    conn = connect(v)
    for t in (3, 7, 200):
        for send in (
            lambda: conn.mav.mission_count_send(1, 1, 2, t),
            lambda: conn.mav.mission_request_list_send(1, 1, t),
            lambda: conn.mav.mission_clear_all_send(1, 1, t),
        ):
            send()
            ack = wait_msg(conn, "MISSION_ACK", timeout=3)
            assert ack is not None, f"no MISSION_ACK for mission_type {t}"
            assert ack.type == mav.MAV_MISSION_UNSUPPORTED and ack.mission_type == t


def test_fence_item_in_a_mission_upload_does_not_stop_the_transfer(vehicle):
    """Item 8: the MISSION upload goes on after a stray FENCE item."""
    v = vehicle()
    conn = connect(v)
    mt = mav.MAV_MISSION_TYPE_MISSION

    def item(seq, mission_type):
        conn.mav.mission_item_int_send(
            1, 1, seq, 2, 42703, 0, 1, 2.0, 10.0, 0, 0, 0, 0, 0, mission_type
        )

    conn.mav.mission_count_send(1, 1, 2, mt)
    req = wait_msg(conn, "MISSION_REQUEST_INT", timeout=3, cond=lambda m: m.seq == 0)
    assert req is not None
    item(0, mt)
    assert wait_msg(conn, "MISSION_REQUEST_INT", timeout=3, cond=lambda m: m.seq == 1)
    item(1, mav.MAV_MISSION_TYPE_FENCE)
    ack = wait_msg(conn, "MISSION_ACK", timeout=3)
    assert ack is not None and ack.mission_type == mav.MAV_MISSION_TYPE_FENCE
    again = wait_msg(conn, "MISSION_REQUEST_INT", timeout=3, cond=lambda m: m.seq == 1)
    assert again is not None and again.mission_type == mt, "the MISSION transfer stopped"
    item(1, mt)
    ack = wait_msg(conn, "MISSION_ACK", timeout=3, cond=lambda m: m.mission_type == mt)
    assert ack is not None and ack.type == mav.MAV_MISSION_ACCEPTED


def test_mavsdk_hold_is_refused_not_read_as_land(vehicle):
    """MAVSDK's hold() sends DO_SET_MODE(1, 4, 4) (PX4 AUTO/LOITER): armed, it used to land."""
    v = vehicle()
    conn = connect(v)
    with heartbeats(conn, 0.5):
        arm(conn)
        ack = command(conn, mav.MAV_CMD_DO_SET_MODE, 1, 4, 4)
        assert ack is not None and ack.result == mav.MAV_RESULT_DENIED
        assert wait_mode(conn, 1, timeout=3, armed=True) is not None, "must stay in HOLD"
        ack = command(conn, mav.MAV_CMD_NAV_LAND)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
        assert wait_mode(conn, 4, timeout=3) is not None


def test_arm_refused_while_the_rig_falls(vehicle):
    """Item 1: on `rig`, an ARM 0.15 s after a forced disarm in flight was accepted mid-fall."""
    v = vehicle(extra=("--profile", "rig"))
    conn = connect(v)
    with heartbeats(conn, 0.5):
        arm(conn)
        assert set_mode(conn, 2).result == mav.MAV_RESULT_ACCEPTED
        deadline = time.monotonic() + 20
        up = None
        while time.monotonic() < deadline and up is None:
            send_setpoint(conn, 12.0, 0.0)
            up = wait_msg(conn, "ATTITUDE", timeout=0.2, cond=lambda m: m.roll > 0.15)
        assert up is not None, "the rig never climbed"
        ack = command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
        time.sleep(0.15)
        ack = command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack is not None and ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED, ack
        # Once it rests on its stop, arming works again.
        arm(conn, attempts=40)


def test_params_file_with_one_string_value_keeps_its_valid_entries(vehicle, tmp_path):
    """Item 9: one string value made the whole file 'corrupt': valid entries ignored, nothing
    saved for the run. Also: a stale temporary file of a killed writer is cleaned up."""
    params = tmp_path / "params.toml"
    params.write_text('[params]\nREF_WN = 3.0\nA = "x"\n')
    stale = tmp_path / ".params.toml.tmp2147483647"
    stale.write_text("half a file")
    v = vehicle(params=params)
    conn = connect(v)
    assert abs(param_get(conn, "REF_WN").param_value - 3.0) < 1e-6, "valid entry ignored"
    assert not stale.exists(), "stale temporary file left behind"
    conn.mav.param_set_send(1, 1, b"REF_WN", 4.0, mav.MAV_PARAM_TYPE_REAL32)
    m = wait_msg(conn, "PARAM_VALUE", timeout=3, cond=lambda m: m.param_id == "REF_WN")
    assert m is not None and abs(m.param_value - 4.0) < 1e-6
    # Acknowledged means on disk: the file holds the value the moment PARAM_VALUE arrives.
    assert "REF_WN = 4.0" in params.read_text(), params.read_text()


def test_params_pointing_at_a_directory_is_told_to_ground_stations(vehicle, tmp_path):
    """Also seen: with --params at a directory, sets were accepted with no warning that nothing
    is saved, and PREFLIGHT_STORAGE was ACCEPTED."""
    d = tmp_path / "not-a-file"
    d.mkdir()
    v = vehicle(params=d)
    conn = connect(v)
    conn.mav.param_set_send(1, 1, b"REF_WN", 4.0, mav.MAV_PARAM_TYPE_REAL32)
    text = wait_msg(conn, "STATUSTEXT", timeout=3, cond=lambda m: "NOT saved" in m.text)
    assert text is not None, "no warning that the set is not saved"
    ack = command(conn, mav.MAV_CMD_PREFLIGHT_STORAGE, 1)
    assert ack is not None and ack.result == mav.MAV_RESULT_FAILED


def test_preflight_storage_without_params_is_denied(vehicle_bin, run_supported, tmp_path):
    """Also seen: PREFLIGHT_STORAGE without --params was ACCEPTED (nothing can be saved)."""
    port = free_udp_port()
    proc = subprocess.Popen(
        [str(vehicle_bin), "run", "--link", f"udpin:127.0.0.1:{port}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        conn = gcs(port)
        assert wait_heartbeat(conn, timeout=10) is not None
        ack = command(conn, mav.MAV_CMD_PREFLIGHT_STORAGE, 1)
        assert ack is not None and ack.result == mav.MAV_RESULT_DENIED
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_frames_from_system_id_zero_are_not_answered(vehicle):
    """Also seen: frames from system id 0 (the broadcast address) were answered."""
    v = vehicle()
    connect(v)  # so the vehicle is up
    s = raw_socket()
    p = packer(0)
    s.sendto(bytes(p.command_long_encode(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0).pack(p)),
             ("127.0.0.1", v.port))
    deadline = time.monotonic() + 1.5
    s.settimeout(0.2)
    while time.monotonic() < deadline:
        try:
            data, _ = s.recvfrom(4096)
        except socket.timeout:
            continue
        # msg id 77 (COMMAND_ACK) must not come back; telemetry to the new peer is fine.
        assert not (data[0] == 0xFD and int.from_bytes(data[7:10], "little") == 77), "answered"


def test_one_gcs_cannot_silence_another_gcs_attitude(vehicle):
    """Item 5: message intervals were global: one GCS could set another's ATTITUDE off."""
    v = vehicle()
    a = connect(v)
    b = connect(v, source_system=250)
    with heartbeats(a, 0.5), heartbeats(b, 0.5):
        ack = command(b, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -1)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
        ack = command(b, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, -1)
        assert ack is not None and ack.result == mav.MAV_RESULT_DENIED, "HEARTBEAT stays on"
        got = attitude_count_over(a, 3000)
        assert got >= 57, f"GCS a got {got} ATTITUDE in 3 s of vehicle time after b turned it off"
        time.sleep(0.5)
        while b.recv_match(blocking=False) is not None:
            pass
        assert wait_msg(b, "ATTITUDE", timeout=1.5) is None, "b asked for no ATTITUDE"
