"""The vehicle's UDP link seen from outside: hostile datagrams, MAVLink 1, several ground
stations, signing, and the .tlog file, all against the real `heli-vehicle run` on 127.0.0.1.

Commands used here are ones any vehicle must answer the same way: an unknown MAV_CMD (60123)
must get exactly COMMAND_ACK MAV_RESULT_UNSUPPORTED, addressed to its sender.
"""

import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

from conftest import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    drain,
    gcs,
    heartbeats,
    send_heartbeat,
    wait_heartbeat,
    wait_msg,
)
from pymavlink.dialects.v10 import ardupilotmega as v1
from pymavlink.dialects.v20 import ardupilotmega as v2

UNKNOWN_COMMAND = 60123
MAV_RESULT_UNSUPPORTED = 3
KEY = "6b3f1c0e9a4d2b7f8e5a1c3d9b0f4e2a7c6d5b8a9e0f1d2c3b4a5968778695a4"
WRONG_KEY = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff"


def raw_socket():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.2)
    return s


def raw_wait(sock, cond, timeout=5.0):
    """First MAVLink 2 message on a raw socket satisfying `cond`, or None (bounded)."""
    parser = v2.MAVLink(None)
    parser.robust_parsing = True
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            data, _ = sock.recvfrom(65536)
        except socket.timeout:
            continue
        for msg in parser.parse_buffer(data) or []:
            if msg.get_type() != "BAD_DATA" and cond(msg):
                return msg
    return None


def raw_any(sock, timeout):
    """The first datagram of any content on a raw socket within `timeout`, or None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            data, _ = sock.recvfrom(65536)
            return data
        except socket.timeout:
            continue
    return None


def v1_frame(msg, seq=0):
    mav = v1.MAVLink(None, srcSystem=GCS_SYSTEM_ID, srcComponent=GCS_COMPONENT_ID)
    mav.seq = seq
    return bytes(msg.pack(mav))


def v2_frame(msg, seq=0):
    mav = v2.MAVLink(None, srcSystem=GCS_SYSTEM_ID, srcComponent=GCS_COMPONENT_ID)
    mav.seq = seq
    return bytes(msg.pack(mav))


def is_unsupported_ack(m):
    return (
        m.get_type() == "COMMAND_ACK"
        and m.command == UNKNOWN_COMMAND
        and m.result == MAV_RESULT_UNSUPPORTED
    )


def send_unknown_command(conn, confirmation=0):
    with conn.heli_lock:
        conn.mav.command_long_send(1, 1, UNKNOWN_COMMAND, confirmation, 0, 0, 0, 0, 0, 0, 0)


def test_mavlink1_frames_are_accepted(vehicle):
    v = vehicle()
    s = raw_socket()
    hb = v1.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    cmd = v1.MAVLink_command_long_message(1, 1, UNKNOWN_COMMAND, 0, 0, 0, 0, 0, 0, 0, 0)
    s.sendto(v1_frame(hb, 0), ("127.0.0.1", v.port))
    s.sendto(v1_frame(cmd, 1), ("127.0.0.1", v.port))
    ack = raw_wait(s, is_unsupported_ack)
    assert ack is not None, "no COMMAND_ACK UNSUPPORTED for a MAVLink 1 command\n" + v.output()
    assert (ack.target_system, ack.target_component) == (GCS_SYSTEM_ID, GCS_COMPONENT_ID)
    assert v.alive()


def test_garbage_and_truncated_datagrams_are_ignored(vehicle):
    v = vehicle()
    s = raw_socket()
    addr = ("127.0.0.1", v.port)
    hb = v2_frame(v2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    cmd = v2_frame(v2.MAVLink_command_long_message(1, 1, UNKNOWN_COMMAND, 0, 0, 0, 0, 0, 0, 0, 0))
    junk = [
        b"",
        b"\x00" * 10,
        os.urandom(300),
        b"\xfd" * 64,
        b"\xfe\xff" + os.urandom(20),
        hb[:-1],  # truncated
        cmd[: len(cmd) // 2],  # truncated command: must not be acted on
        hb[:5] + bytes([hb[5] ^ 0xFF]) + hb[6:],  # bad CRC
        os.urandom(65000),
    ]
    for d in junk:
        s.sendto(d, addr)
    # A good command behind junk in the same datagram, then after a truncated frame.
    s.sendto(b"garbage" + hb + cmd, addr)
    ack = raw_wait(s, is_unsupported_ack)
    assert ack is not None, "valid frames behind junk were lost\n" + v.output()
    s.sendto(cmd[:-3], addr)
    s.sendto(cmd, addr)
    assert raw_wait(s, is_unsupported_ack) is not None, "frame after a truncated one was lost"
    assert v.alive()
    # Still a working vehicle for a normal ground station.
    conn = gcs(v.port)
    assert wait_heartbeat(conn) is not None


def test_each_command_gets_one_ack(vehicle):
    v = vehicle()
    conn = gcs(v.port)
    assert wait_heartbeat(conn) is not None
    send_unknown_command(conn)
    msgs = drain(conn, 1.5)
    acks = [m for m in msgs if is_unsupported_ack(m)]
    assert len(acks) == 1, f"expected one ACK, got {len(acks)}"


def test_two_ground_stations_are_served_at_once(vehicle):
    v = vehicle()
    a = gcs(v.port)
    b = gcs(v.port, source_system=254)
    assert wait_heartbeat(a) is not None
    assert wait_heartbeat(b) is not None
    # Both keep getting heartbeats while both are talking (not only the last one to speak).
    send_heartbeat(a)
    send_heartbeat(b)
    for conn in (a, b):
        assert wait_heartbeat(conn, timeout=3.0, keep_sending=False) is not None
    # Each one's command is answered to it.
    send_unknown_command(a)
    assert wait_msg(a, "COMMAND_ACK", 5, is_unsupported_ack) is not None
    send_unknown_command(b)
    ack = wait_msg(b, "COMMAND_ACK", 5, is_unsupported_ack)
    assert ack is not None and ack.target_system == 254


def test_sequence_numbers_have_no_gaps_per_ground_station(vehicle):
    v = vehicle()
    a = gcs(v.port)
    b = gcs(v.port, source_system=254)
    assert wait_heartbeat(a) is not None
    assert wait_heartbeat(b) is not None
    # b alone asks for things: a must not see the replies to b as lost packets.
    with heartbeats(a, 0.5), heartbeats(b, 0.5):
        for i in range(5):
            send_unknown_command(b, confirmation=0)
            time.sleep(0.05)
        msgs = drain(a, 2.0)
    # Read ids and sequence from the raw frame: pymavlink 2.4.50 does not know every message
    # the vehicle sends (e.g. CURRENT_MODE, 436) and reports those with seq 0.
    frames = [bytes(m.get_msgbuf()) for m in msgs]
    seqs = [f[4] for f in frames if len(f) > 6 and f[0] == 0xFD and f[5] == 1]
    assert len(seqs) >= 2, "too few vehicle messages to judge"
    gaps = [(x, y) for x, y in zip(seqs, seqs[1:]) if (y - x) % 256 != 1]
    assert not gaps, f"sequence gaps seen by station a: {gaps[:5]}"


def test_signed_ground_station_is_served(vehicle):
    v = vehicle(signing_key=KEY)
    conn = gcs(v.port, signing_key=KEY)
    hb = wait_heartbeat(conn)
    assert hb is not None, "signed ground station got no heartbeat\n" + v.output()
    assert hb._signed, "the vehicle's frames must be signed"
    send_unknown_command(conn)
    ack = wait_msg(conn, "COMMAND_ACK", 5, is_unsupported_ack)
    assert ack is not None and ack._signed


def signed_packer(key_hex, source_system):
    """A pymavlink packer for a raw socket, signing with `key_hex` (None: unsigned)."""
    mav = v2.MAVLink(None, srcSystem=source_system, srcComponent=GCS_COMPONENT_ID)
    if key_hex:
        mav.signing.secret_key = bytes.fromhex(key_hex)
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 1
        mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
    return mav


def test_unsigned_and_wrong_key_clients_are_refused(vehicle):
    v = vehicle(signing_key=KEY)
    good = gcs(v.port, signing_key=KEY)
    assert wait_heartbeat(good) is not None
    # Raw sockets, so that any datagram the vehicle sends them is seen, signed or not.
    for key, sysid in ((None, 250), (WRONG_KEY, 251)):
        s = raw_socket()
        mav = signed_packer(key, sysid)
        for msg in (
            mav.heartbeat_encode(6, 8, 0, 0, 4),
            mav.command_long_encode(1, 1, UNKNOWN_COMMAND, 0, 0, 0, 0, 0, 0, 0, 0),
            mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),  # ARM
            mav.heartbeat_encode(6, 8, 0, 0, 4),
        ):
            s.sendto(bytes(msg.pack(mav)), ("127.0.0.1", v.port))
        got = raw_any(s, timeout=2.5)
        assert got is None, f"client with key {key!r} got a datagram from the vehicle: {got[:16].hex()}"
    # The refused ARMs did not arm the vehicle.
    hb = wait_heartbeat(good)
    assert hb is not None
    assert not hb.base_mode & 128, "an unsigned or wrong-key ARM armed the vehicle"


def test_signing_key_is_required_to_be_valid(vehicle_bin, run_supported, tmp_path):
    bad = tmp_path / "bad.key"
    bad.write_text("not-a-key\n")
    r = subprocess.run(
        [str(vehicle_bin), "run", "--link", "udpin:127.0.0.1:0", "--signing-key", str(bad),
         "--params", str(tmp_path / "p.toml")],
        capture_output=True, text=True, timeout=30,
    )
    assert r.returncode != 0
    assert "64 hex" in r.stderr, r.stderr
    assert "not-a-key" not in r.stderr, "a key file's content must not be echoed"


def read_tlog(path):
    """(timestamp_us, frame bytes) of every record in a .tlog of MAVLink 2 frames."""
    data = Path(path).read_bytes()
    out, pos = [], 0
    for _ in range(1_000_000):
        if pos >= len(data):
            break
        (ts,) = struct.unpack(">Q", data[pos:pos + 8])
        frame = data[pos + 8:]
        assert frame[0] in (0xFD, 0xFE), f"record at {pos} is not a frame"
        length = (12 if frame[0] == 0xFD else 8) + frame[1]
        if frame[0] == 0xFD and frame[2] & 1:
            length += 13
        out.append((ts, frame[:length]))
        pos += 8 + length
    return out


def test_tlog_has_both_directions_and_no_signatures(vehicle):
    v = vehicle(signing_key=KEY, log=True)
    start_us = time.time() * 1e6
    conn = gcs(v.port, signing_key=KEY)
    assert wait_heartbeat(conn) is not None
    # SETUP_SIGNING carries the key itself: it must never reach the log. (Same key again, so
    # the session goes on.)
    with conn.heli_lock:
        conn.mav.setup_signing_send(1, 1, list(bytes.fromhex(KEY)), int((time.time() - 1420070400) * 1e5))
    # No sleep: the vehicle handles datagrams in order, so the ACK below comes after it.
    send_unknown_command(conn)
    assert wait_msg(conn, "COMMAND_ACK", 5, is_unsupported_ack) is not None
    assert v.stop() == 0, "vehicle did not exit cleanly on SIGTERM\n" + v.output()
    records = read_tlog(v.log)
    assert records, "empty tlog"
    for ts, frame in records:
        assert start_us - 60e6 < ts < time.time() * 1e6 + 60e6, "tlog time is not wall-clock µs"
        if frame[0] == 0xFD:
            assert not frame[2] & 1, "a signed frame reached the log"
    raw = Path(v.log).read_bytes()
    assert bytes.fromhex(KEY) not in raw and KEY.encode() not in raw
    mlog = Path(sys.executable).parent / "mavlogdump.py"
    r = subprocess.run(
        [sys.executable, str(mlog), "--show-source", str(v.log)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    assert "HEARTBEAT" in r.stdout and "COMMAND_ACK" in r.stdout
    assert "COMMAND_LONG" in r.stdout, "received frames missing from the log"
    assert "BAD_DATA" not in r.stdout
