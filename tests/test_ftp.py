"""MAVLink FTP and component metadata, end to end: a ground station that knows nothing of this
project (MAVProxy's `param` and `ftp` modules) downloads the parameters as
`@PARAM/param.pck`, and a pymavlink client finds the component metadata through
REQUEST_MESSAGE(COMPONENT_METADATA) and downloads it over FTP, checking the CRCs.

Every wait is bounded in time and in messages read."""

import json
import struct
import subprocess
import sys
import threading
import time
import zlib

from pymavlink import mavutil

from conftest import free_udp_port, gcs, wait_heartbeat
from gcs_util import gcs_bin, ok, run_gcs  # noqa: F401
from test_gcs_fleet import mavproxy_ready  # noqa: F401
from test_params import list_all
from vehicle_util import command, wait_msg

OP_TERMINATE, OP_LIST, OP_OPEN_RO, OP_READ, OP_CREATE, OP_BURST = 1, 3, 4, 5, 6, 15
OP_ACK, OP_NAK = 128, 129
ERR_EOF, ERR_PROTECTED, ERR_NOT_FOUND = 6, 9, 10
COMPONENT_METADATA, COMPONENT_INFORMATION = 397, 395
REQUEST_MESSAGE = 512
MAVPROXY_WAIT_S = 40.0


def mftp_crc(data):
    """CRC-32 from a zero seed without final inversion (MAVProxy's `local_file_crc`)."""
    return zlib.crc32(data, 0xFFFFFFFF) ^ 0xFFFFFFFF


class FtpClient:
    """The smallest FTP client: one request at a time, each answer awaited (bounded)."""

    def __init__(self, conn, session=7):
        self.conn, self.seq, self.session = conn, 0, session

    def request(self, opcode, offset=0, data=b"", size=None):
        size = len(data) if size is None else size
        payload = struct.pack("<HBBBBBBI", self.seq, self.session, opcode, size, 0, 0, 0, offset)
        payload = (payload + data).ljust(251, b"\0")
        seq = self.seq
        self.seq = (self.seq + 1) % 65536
        with self.conn.heli_lock:
            self.conn.mav.file_transfer_protocol_send(0, 1, 1, list(payload))
        replies = []
        for _ in range(64):
            # A reply carries seq + 1; a burst's packets are numbered on from there (MAVSDK
            # drops a packet that repeats the previous one's seq as a duplicate).
            want = (seq + 1 + len(replies)) % 65536
            m = wait_msg(self.conn, "FILE_TRANSFER_PROTOCOL", timeout=3.0,
                         cond=lambda m: struct.unpack("<H", bytes(m.payload[:2]))[0] == want)
            assert m is not None, f"no reply to opcode {opcode}"
            raw = bytes(m.payload)
            (_, session, op, size, req, burst, _, offset) = struct.unpack("<HBBBBBBI", raw[:12])
            replies.append((op, req, burst, offset, raw[12:12 + size], session))
            if opcode != OP_BURST or burst or op == OP_NAK:
                return replies
        raise AssertionError("burst without end")

    def get(self, path):
        (op, req, _, _, data, session), = self.request(OP_OPEN_RO, data=path.encode())
        assert (op, req) == (OP_ACK, OP_OPEN_RO), f"open {path}: {data!r}"
        size = struct.unpack("<I", data[:4])[0]
        out = b""
        for _ in range(1000):
            (op, _, _, offset, data, _), = self.request(OP_READ, offset=len(out), size=239)
            if op == OP_NAK:
                assert data[0] == ERR_EOF, data
                break
            assert offset == len(out)
            out += data
        self.request(OP_TERMINATE)
        assert len(out) == size, (len(out), size)
        return out


def unknown_payload(m, length):
    """The zero-extended payload of a message pymavlink 2.4.50 does not know (it has neither
    COMPONENT_METADATA nor COMPONENT_INFORMATION): MAVLink 2 header 10 bytes, length at 1."""
    buf = bytes(m.data)
    assert buf[0] == 0xFD, "MAVLink 2 frame"
    return buf[10:10 + buf[1]].ljust(length, b"\0")


def cstr(b):
    return b.split(b"\0", 1)[0].decode()


def request_unknown(conn, msg_id, length):
    """REQUEST_MESSAGE for `msg_id`: ACCEPTED, then the message's payload."""
    ack = command(conn, REQUEST_MESSAGE, msg_id)
    assert ack is not None and ack.result == 0, ack
    m = wait_msg(conn, f"UNKNOWN_{msg_id}", timeout=3.0)
    assert m is not None, f"no message {msg_id}"
    return unknown_payload(m, length)


def all_param_values(conn):
    """Every PARAM_VALUE after PARAM_REQUEST_LIST, by name, in index order."""
    count, got = list_all(conn, timeout=20.0)
    assert count is not None and sorted(got) == list(range(count)), f"{len(got)} of {count}"
    return {got[i].param_id: got[i].param_value for i in range(count)}


def test_mavproxy_param_ftp_matches_param_value(vehicle, mavproxy_ready, tmp_path):  # noqa: F811
    v = vehicle()
    log = tmp_path / "mavproxy.txt"
    with open(log, "wb") as out:
        mp = subprocess.Popen(
            [sys.executable, "-m", "MAVProxy.mavproxy",
             "--master", f"udpout:127.0.0.1:{v.port}",
             "--default-modules=param,ftp", "--state-basedir", str(tmp_path)],
            cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.PIPE,
        )

    def wait_output(fragment):
        deadline = time.monotonic() + MAVPROXY_WAIT_S
        while time.monotonic() < deadline:
            if fragment in log.read_text(errors="replace"):
                return True
            assert mp.poll() is None, log.read_text(errors="replace")
            time.sleep(0.2)
        return False

    try:
        # MAVProxy fetches the parameters by FTP on connect (its param_ftp setting).
        assert wait_output("parameters (ftp)"), log.read_text(errors="replace")
        mp.stdin.write(b"ftp get @PARAM/param.pck got.pck\n")
        mp.stdin.flush()
        assert wait_output("to got.pck"), log.read_text(errors="replace")
        mp.stdin.write(b"exit\n")
        mp.stdin.close()
    finally:
        # What is checked below is on disk already; MAVProxy's own shutdown is not the test.
        try:
            mp.wait(timeout=10)
        except subprocess.TimeoutExpired:
            mp.terminate()
            try:
                mp.wait(timeout=10)
            except subprocess.TimeoutExpired:
                mp.kill()
                mp.wait(timeout=10)
    from MAVProxy.modules.lib import param_ftp

    pdata = param_ftp.ftp_param_decode((tmp_path / "got.pck").read_bytes())
    assert pdata is not None
    ftp_values = {n.decode(): val for (n, val, ptype) in pdata.params}
    conn = gcs(v.port)
    assert wait_heartbeat(conn, timeout=10) is not None
    values = all_param_values(conn)
    assert list(ftp_values) == list(values), "same names, in PARAM_VALUE index order"
    for name, val in values.items():
        assert abs(ftp_values[name] - val) <= 1e-6 * max(1.0, abs(val)), name
    text = log.read_text(errors="replace")
    assert f"Received {len(values)} parameters (ftp)" in text, text
    # The parameter file MAVProxy wrote from its FTP download has the same values.
    saved = dict(line.split()[:2] for line in (tmp_path / "mav.parm").read_text().splitlines()
                 if line.strip())
    assert set(saved) == set(values)
    for name, val in values.items():
        assert abs(float(saved[name]) - val) <= 1e-6 * max(1.0, abs(val)), name


def test_component_metadata_is_found_and_downloaded_over_ftp(vehicle):
    v = vehicle()
    conn = gcs(v.port)
    assert wait_heartbeat(conn, timeout=10) is not None
    ack = command(conn, REQUEST_MESSAGE, 148)
    av = wait_msg(conn, "AUTOPILOT_VERSION", timeout=3.0)
    assert ack is not None and av is not None
    assert av.capabilities & mavutil.mavlink.MAV_PROTOCOL_CAPABILITY_FTP, "FTP advertised"
    # COMPONENT_METADATA: time_boot_ms, file_crc, uri[100].
    p = request_unknown(conn, COMPONENT_METADATA, 108)
    crc, uri = struct.unpack("<I", p[4:8])[0], cstr(p[8:108])
    assert uri == "mftp://metadata/general.json"
    # COMPONENT_INFORMATION: time_boot_ms, general crc, peripherals crc, two uri[100].
    p = request_unknown(conn, COMPONENT_INFORMATION, 212)
    assert struct.unpack("<I", p[4:8])[0] == crc and cstr(p[12:112]) == uri
    assert cstr(p[112:212]) == ""

    ftp = FtpClient(conn)
    general_bytes = ftp.get(uri[len("mftp://"):])
    assert mftp_crc(general_bytes) == crc
    general = json.loads(general_bytes)
    entry = next(t for t in general["metadataTypes"] if t["type"] == 1)
    params_bytes = ftp.get(entry["uri"][len("mftp://"):])
    assert mftp_crc(params_bytes) == entry["fileCrc"]
    meta = {p["name"]: p for p in json.loads(params_bytes)["parameters"]}
    values = all_param_values(conn)
    assert list(meta) == list(values)
    fs = meta["FS_GCS_ACTION"]
    assert [x["value"] for x in fs["values"]] == [0, 1, 4]
    t = meta["FS_GCS_TIMEOUT"]
    assert (t["units"], t["min"], t["max"], t["type"]) == ("s", 0.5, 600.0, "Float")
    assert t["shortDesc"] and abs(t["default"] - values["FS_GCS_TIMEOUT"]) < 1e-6

    # A burst read returns the same bytes; nothing can be written.
    (op, _, _, _, data, _), = ftp.request(OP_OPEN_RO, data=b"metadata/parameters.json")
    assert op == OP_ACK
    burst = ftp.request(OP_BURST, offset=0, size=200)
    assert burst[-1][2] == 1 and all(r[0] == OP_ACK for r in burst)
    assert b"".join(r[4] for r in burst) == params_bytes[:len(burst) * 200]
    ftp.request(OP_TERMINATE)
    (op, _, _, _, data, _), = ftp.request(OP_CREATE, data=b"metadata/evil.json")
    assert (op, data[0]) == (OP_NAK, ERR_PROTECTED)
    (op, _, _, _, data, _), = ftp.request(OP_OPEN_RO, data=b"/etc/passwd")
    assert (op, data[0]) == (OP_NAK, ERR_NOT_FOUND)
    (op, _, _, _, data, _), = ftp.request(OP_LIST, data=b"/")
    assert op == OP_ACK and data.split(b"\0")[:2] == [b"D@PARAM", b"Dmetadata"]


def test_heli_gcs_shows_description_and_range_from_the_vehicle(vehicle, gcs_bin):  # noqa: F811
    v = vehicle()
    lk = ["--link", f"udpout:127.0.0.1:{v.port}"]
    got = json.loads(ok(run_gcs(gcs_bin, "param", "get", "FS_GCS_ACTION", "--json", *lk)))
    meta = got["metadata"]
    assert meta is not None, got
    assert [x["value"] for x in meta["values"]] == [0, 1, 4]
    assert meta["description"] and meta["range"] == "0 none, 1 HOLD, 4 LAND"
    assert got["metadata_note"] is None
    t = json.loads(ok(run_gcs(gcs_bin, "param", "get", "FS_GCS_TIMEOUT", "--json", *lk)))
    assert (t["metadata"]["units"], t["metadata"]["min"], t["metadata"]["max"]) == ("s", 0.5, 600.0)
    human = ok(run_gcs(gcs_bin, "param", "get", "FS_GCS_TIMEOUT", *lk))
    assert "accepted 0.5 .. 600" in human and "s" in human, human
    listed = json.loads(ok(run_gcs(gcs_bin, "param", "list", "--json", *lk)))
    assert set(listed["metadata"]) == set(listed["params"])
    assert all(m is not None for m in listed["metadata"].values())


def fake_vehicle_without_metadata(port, stop, seconds=60.0):
    """A vehicle that knows nothing of component metadata: heartbeats, two parameters, and
    REQUEST_MESSAGE answered UNSUPPORTED. Runs until `stop` is set or `seconds` pass."""
    m = mavutil.mavlink
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=1,
                                      source_component=1)
    params = [("CTRL_TYPE", 0.0), ("REF_WN", 4.5)]
    deadline = time.monotonic() + seconds
    next_hb = 0.0
    while not stop.is_set() and time.monotonic() < deadline:
        if time.monotonic() >= next_hb:
            conn.mav.heartbeat_send(m.MAV_TYPE_HELICOPTER, m.MAV_AUTOPILOT_GENERIC, 1, 0,
                                    m.MAV_STATE_STANDBY)
            next_hb = time.monotonic() + 0.5
        msg = conn.recv_match(blocking=True, timeout=0.1)
        if msg is None:
            continue
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            for i, (n, v) in enumerate(params):
                conn.mav.param_value_send(n.encode(), v, m.MAV_PARAM_TYPE_REAL32, len(params), i)
        elif t == "PARAM_REQUEST_READ":
            for i, (n, v) in enumerate(params):
                if n == msg.param_id or i == msg.param_index:
                    conn.mav.param_value_send(n.encode(), v, m.MAV_PARAM_TYPE_REAL32,
                                              len(params), i)
        elif t == "COMMAND_LONG":
            conn.mav.command_ack_send(msg.command, m.MAV_RESULT_UNSUPPORTED, 0, 0,
                                      msg.get_srcSystem(), msg.get_srcComponent())
    conn.close()


def test_heli_gcs_without_vehicle_metadata_shows_values_and_says_so(gcs_bin):  # noqa: F811
    port = free_udp_port()
    stop = threading.Event()
    t = threading.Thread(target=fake_vehicle_without_metadata, args=(port, stop), daemon=True)
    t.start()
    try:
        lk = ["--link", f"udpout:127.0.0.1:{port}"]
        r = run_gcs(gcs_bin, "param", "get", "REF_WN", "--json", *lk)
        got = json.loads(ok(r))
        assert abs(got["value"] - 4.5) < 1e-6 and got["metadata"] is None, got
        assert "no parameter metadata from the vehicle" in got["metadata_note"], got
        assert "UNSUPPORTED" in got["metadata_note"], got
        r = run_gcs(gcs_bin, "param", "list", *lk)
        out = ok(r)
        assert "REF_WN" in out and "CTRL_TYPE" in out, out
        assert "no parameter metadata from the vehicle" in r.stderr, r.stderr
    finally:
        stop.set()
        t.join(timeout=10)
