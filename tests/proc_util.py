"""Process and port helpers shared by the end-to-end tests (conftest, gcs_util, test_netem, ...)
and the measuring scripts (scripts/bench-*.py, scripts/param-set-flood.py). No pytest here, so a
script can import it: `sys.path.insert(0, "tests")`. Every wait is bounded.
"""

import os
import socket
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BUILD_TIMEOUT_S = 1200.0


def free_udp_port():
    """A UDP port on 127.0.0.1 that was free a moment ago (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def udp_socket(port):
    """(rx_queue bytes, drops) of the socket bound to local UDP `port`, from /proc/net/udp:
    the kernel's own count of the datagrams it dropped at that socket (a full receive buffer).
    None when no such socket (or no /proc)."""
    try:
        with open("/proc/net/udp") as f:
            lines = f.readlines()[1:]
    except OSError:
        return None
    for line in lines:
        cols = line.split()
        if cols[1].endswith(f":{port:04X}"):
            return int(cols[4].split(":")[1], 16), int(cols[12])
    return None


def stop(proc, timeout=10.0):
    """Terminate `proc`, and kill it if it has not exited within `timeout` s."""
    proc.terminate()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=timeout)


def workspace_binary(env_var, package, name):
    """Path to a workspace binary: $`env_var` if set (it must be a file), else
    target/debug/`name` built once with `cargo build -p package --bin name`."""
    override = os.environ.get(env_var)
    if override:
        path = Path(override)
        assert path.is_file(), f"{env_var}={override} is not a file"
        return path
    subprocess.run(
        ["cargo", "build", "-p", package, "--bin", name],
        cwd=REPO,
        check=True,
        timeout=BUILD_TIMEOUT_S,
    )
    return REPO / "target" / "debug" / name
