"""Helpers of the heli-gcs end-to-end tests: the ground-station binary, running it with a
bounded time, and reading its JSON. Every run has a timeout; every wait is bounded.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from proc_util import workspace_binary

RUN_TIMEOUT_S = 60.0


@pytest.fixture(scope="session")
def gcs_bin():
    """Path to heli-gcs: $HELI_GCS_BIN, or target/debug/heli-gcs built once."""
    return workspace_binary("HELI_GCS_BIN", "heli-gcs", "heli-gcs")


def run_gcs(gcs_bin, *args, timeout=RUN_TIMEOUT_S, cwd=None):
    """Run heli-gcs with `args`; the CompletedProcess (stdout/stderr as text)."""
    return subprocess.run(
        [str(gcs_bin), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        stdin=subprocess.DEVNULL,
    )


def link(vehicle):
    """The --link option that reaches a conftest vehicle (it listens on udpin)."""
    return ["--link", f"udpout:127.0.0.1:{vehicle.port}"]


def ok(result):
    """Assert a run succeeded; its stdout."""
    assert result.returncode == 0, (
        f"exit {result.returncode}\n--- stdout ---\n{result.stdout}\n--- stderr ---\n{result.stderr}"
    )
    return result.stdout


def refused(result, *fragments):
    """Assert a run failed with every fragment in its error message; the message."""
    assert result.returncode != 0, f"expected a failure, got success:\n{result.stdout}"
    for f in fragments:
        assert f in result.stderr, f"{f!r} not in error:\n{result.stderr}"
    return result.stderr


def status(gcs_bin, *link_args):
    """`status --json` as a dict {sysid: vehicle}."""
    out = ok(run_gcs(gcs_bin, "status", "--json", *link_args))
    return {v["sysid"]: v for v in json.loads(out)["vehicles"]}


def venv_script(name):
    """A script installed next to this Python (mavlogdump.py, mavproxy.py)."""
    return Path(sys.executable).parent / name
