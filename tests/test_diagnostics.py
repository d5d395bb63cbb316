"""Diagnostics of the vehicle: the tracing subscriber on stderr (`--log-level`, RUST_LOG)."""

import os
import subprocess
import time
from pathlib import Path

from vehicle_util import connect

CORRUPT = "garbage [[[\n"


def stderr_after(vehicle, seconds=1.0):
    """The vehicle's stderr once it has run `seconds` and been stopped (bounded)."""
    time.sleep(seconds)
    vehicle.stop()
    return Path(vehicle.stderr_path).read_text(errors="replace")


def corrupt_params(tmp_path, name):
    p = tmp_path / name
    p.write_text(CORRUPT)
    return p


def test_corrupt_params_file_is_a_warning_on_stderr_by_default(vehicle, tmp_path):
    v = vehicle(params=corrupt_params(tmp_path, "a.toml"))
    connect(v).close()
    err = stderr_after(v)
    warn = [line for line in err.splitlines() if " WARN " in line and "corrupt" in line]
    assert warn, err
    # Logs captured to a file carry no colour escapes.
    assert "\x1b[" not in err, err
    # The operator's start-up line stays plain and first-class.
    assert any(line.startswith("heli-vehicle: system 1 on udpin:") for line in err.splitlines()), err


def test_log_level_error_silences_warnings(vehicle, tmp_path):
    v = vehicle(params=corrupt_params(tmp_path, "b.toml"), extra=["--log-level", "error"])
    err = stderr_after(v)
    assert "corrupt" not in err, err
    assert "heli-vehicle: system 1 on udpin:" in err, err


def run_briefly(vehicle_bin, params, rust_log, seconds=1.5):
    """Run the vehicle for `seconds` (SIGTERM by timeout(1)) with RUST_LOG=`rust_log`; its
    stderr."""
    args = ["timeout", "-s", "TERM", str(seconds), str(vehicle_bin), "run",
            "--link", "udpin:127.0.0.1:0", "--params", str(params)]
    r = subprocess.run(args, env={"PATH": os.environ.get("PATH", "/usr/bin:/bin"),
                                  "RUST_LOG": rust_log},
                       capture_output=True, text=True, timeout=30)
    return r.stderr


def test_rust_log_is_honoured_and_a_bad_one_is_reported(vehicle_bin, run_supported, tmp_path):
    params = corrupt_params(tmp_path, "c.toml")
    quiet = run_briefly(vehicle_bin, params, "error")
    assert "corrupt" not in quiet and "system 1 on" in quiet, quiet
    bad = run_briefly(vehicle_bin, params, "heli=notalevel")
    assert "RUST_LOG" in bad and "ignored" in bad, bad
    assert "corrupt" in bad, bad  # fell back to the default level, not to silence
