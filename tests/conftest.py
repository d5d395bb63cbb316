"""Shared fixtures of the end-to-end suite: the vehicle binary, vehicles on free loopback ports,
pymavlink ground stations with bounded waits.

Every wait here is bounded in time and every loop in count, so a hung vehicle fails a test
instead of hanging CI. Ports are free loopback ports picked at run time.
"""

import contextlib
import os
import subprocess
import threading
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"  # must be set before pymavlink is imported
os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402

from proc_util import BUILD_TIMEOUT_S, REPO, free_udp_port, stop, workspace_binary  # noqa: E402,F401

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190
VEHICLE_SYSTEM_ID = 1
VEHICLE_COMPONENT_ID = 1
START_TIMEOUT_S = 15.0
STOP_TIMEOUT_S = 10.0


def udp_port_bound(port):
    """Whether some socket is bound to UDP `port` (Linux /proc; None if unknown)."""
    seen_table = False
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            with open(table) as f:
                lines = f.readlines()[1:]
        except OSError:
            continue
        seen_table = True
        for line in lines:
            local = line.split()[1]
            if int(local.rsplit(":", 1)[1], 16) == port:
                return True
    return False if seen_table else None


@pytest.fixture(scope="session")
def vehicle_bin():
    """Path to heli-vehicle: $HELI_VEHICLE_BIN, or target/debug/heli-vehicle built once."""
    return workspace_binary("HELI_VEHICLE_BIN", "heli-vehicle", "heli-vehicle")


@pytest.fixture(scope="session")
def run_supported(vehicle_bin):
    """Fail (never skip) when the binary cannot start `run`: a broken binary must not turn
    the end-to-end suite into a row of skips that passes."""
    try:
        r = subprocess.run(
            [str(vehicle_bin), "run", "--help"], capture_output=True, timeout=30
        )
    except subprocess.TimeoutExpired:
        pytest.fail("`heli-vehicle run --help` did not answer within 30 s")
    if r.returncode != 0:
        pytest.fail(
            f"`heli-vehicle run --help` exited with {r.returncode}:\n"
            + r.stderr.decode(errors="replace")[-2000:]
        )
    return True


class Vehicle:
    """A running `heli-vehicle run` process on 127.0.0.1:`port`."""

    def __init__(self, proc, port, workdir, params, log, stdout_path, stderr_path):
        self.proc = proc
        self.port = port
        self.workdir = workdir
        self.params = params
        self.log = log
        self.stdout_path = stdout_path
        self.stderr_path = stderr_path

    def alive(self):
        return self.proc.poll() is None

    def stop(self, timeout=STOP_TIMEOUT_S):
        """SIGTERM, wait up to `timeout`, then SIGKILL. Returns the exit code."""
        if self.proc.poll() is None:
            stop(self.proc, timeout)
        return self.proc.returncode

    def output(self):
        """The process's stdout and stderr so far (for failure messages)."""
        out = Path(self.stdout_path).read_text(errors="replace")
        err = Path(self.stderr_path).read_text(errors="replace")
        return f"--- stdout ---\n{out[-4000:]}\n--- stderr ---\n{err[-4000:]}"


@pytest.fixture
def vehicle(vehicle_bin, run_supported, tmp_path):
    """Factory: `vehicle(speed="1", signing_key=None, log=False, extra=())` starts a vehicle
    on a free loopback port and returns a `Vehicle`. All are stopped at teardown.

    `signing_key` is 64 hex characters written to a key file; `log=True` adds `--log` with a
    file in the test's directory; `params` reuses a parameter file (for restarts).
    """
    started = []

    def start(speed="1", signing_key=None, log=False, params=None, extra=(), port=None):
        n = len(started)
        workdir = tmp_path / f"vehicle{n}"
        workdir.mkdir()
        port = port or free_udp_port()
        params = Path(params) if params else workdir / "params.toml"
        args = [
            str(vehicle_bin),
            "run",
            "--link",
            f"udpin:127.0.0.1:{port}",
            "--speed",
            str(speed),
            "--params",
            str(params),
        ]
        if signing_key:
            key_file = workdir / "signing.key"
            key_file.write_text(signing_key + "\n")
            args += ["--signing-key", str(key_file)]
        log_path = None
        if log:
            log_path = workdir / "flight.tlog"
            args += ["--log", str(log_path)]
        args += list(extra)
        stdout_path, stderr_path = workdir / "stdout.txt", workdir / "stderr.txt"
        with open(stdout_path, "wb") as out, open(stderr_path, "wb") as err:
            proc = subprocess.Popen(args, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
        v = Vehicle(proc, port, workdir, params, log_path, stdout_path, stderr_path)
        started.append(v)
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if not v.alive():
                pytest.fail(f"vehicle exited with {proc.returncode} at start-up\n{v.output()}")
            bound = udp_port_bound(port)
            if bound:
                return v
            if bound is None:  # no /proc: give it a moment and trust the process
                time.sleep(1.0)
                return v
            time.sleep(0.05)
        pytest.fail(f"vehicle did not bind udp port {port} within {START_TIMEOUT_S} s\n{v.output()}")

    yield start
    for v in started:
        v.stop()


def gcs(port, source_system=GCS_SYSTEM_ID, source_component=GCS_COMPONENT_ID, signing_key=None,
        link_id=None, dialect="ardupilotmega"):
    """A pymavlink ground station talking to a vehicle on 127.0.0.1:`port` (udpout: it must
    send something first, e.g. `send_heartbeat`). `signing_key` (hex) signs everything it sends
    and makes it accept only correctly signed frames.

    pymavlink 2.4.50's ardupilotmega (and common) lack AVAILABLE_MODES (435) and CURRENT_MODE
    (436); pass dialect="all" to decode them. pymavlink switches dialects process-wide."""
    conn = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}",
        source_system=source_system,
        source_component=source_component,
        dialect=dialect,
    )
    conn.heli_lock = threading.Lock()  # serialises sends with heartbeat threads (signing state)
    if signing_key:
        conn.setup_signing(bytes.fromhex(signing_key), sign_outgoing=True, link_id=link_id)
    return conn


def send_heartbeat(conn):
    with conn.heli_lock:
        conn.mav.heartbeat_send(
            mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
        )


@contextlib.contextmanager
def heartbeats(conn, period=1.0):
    """Send a heartbeat every `period` s in the background while the block runs."""
    stop = threading.Event()

    def loop():
        while not stop.is_set():
            send_heartbeat(conn)
            stop.wait(period)

    t = threading.Thread(target=loop, daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join(timeout=5)


def wait_msg(conn, msg_type, timeout=5.0, cond=None, max_messages=100_000):
    """The first message of `msg_type` (a name or list of names) satisfying `cond` within
    `timeout` seconds, or None. Bounded in time and in messages read."""
    deadline = time.monotonic() + timeout
    for _ in range(max_messages):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return None
        msg = conn.recv_match(type=msg_type, blocking=True, timeout=remaining)
        if msg is None:
            return None
        if cond is None or cond(msg):
            return msg
    return None


def wait_heartbeat(conn, timeout=5.0, keep_sending=True):
    """The vehicle's HEARTBEAT (system 1, component 1), sending ours meanwhile so a udpout
    connection is heard; None on timeout."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if keep_sending:
            send_heartbeat(conn)
        msg = wait_msg(
            conn,
            "HEARTBEAT",
            timeout=min(1.0, max(0.0, deadline - time.monotonic())),
            cond=lambda m: m.get_srcSystem() == VEHICLE_SYSTEM_ID
            and m.get_srcComponent() == VEHICLE_COMPONENT_ID,
        )
        if msg is not None:
            return msg
    return None


def drain(conn, duration):
    """Every message received during `duration` seconds (bounded)."""
    out = []
    deadline = time.monotonic() + duration
    for _ in range(100_000):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            break
        msg = conn.recv_match(blocking=True, timeout=remaining)
        if msg is not None and msg.get_type() != "BAD_DATA":
            out.append(msg)
    return out
