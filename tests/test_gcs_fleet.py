"""Two vehicles with different system ids, seen and commanded separately by heli-gcs: over
two direct links, and through MAVProxy used as the router (one --master per vehicle, one
--out to the ground station), which is how a fleet scales beyond one link."""

import subprocess
import sys
import time
from pathlib import Path

import pytest

from proc_util import free_udp_port, stop
from gcs_util import gcs_bin, ok, refused, run_gcs, status  # noqa: F401

HERE = Path(__file__).resolve().parent
MAVPROXY_START_S = 30.0


@pytest.fixture(scope="session")
def mavproxy_ready():
    """MAVProxy importable in this venv: installed with --no-deps from the pinned
    requirements-nodeps.txt if tests/run.sh has not done it already."""

    def importable():
        return (
            subprocess.run(
                [sys.executable, "-c", "import MAVProxy.mavproxy"],
                capture_output=True,
                timeout=60,
            ).returncode
            == 0
        )

    if not importable():
        subprocess.run(
            [sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
             "--no-deps", "-r", str(HERE / "requirements-nodeps.txt")],
            check=True,
            timeout=300,
        )
    assert importable(), "MAVProxy does not import (see tests/requirements*.txt)"
    return True


def check_fleet(gcs_bin, lk):  # noqa: F811
    """Both vehicles listed; each commanded on its own, the other unchanged."""
    deadline = time.monotonic() + 20
    fleet = {}
    while time.monotonic() < deadline and set(fleet) != {1, 2}:
        fleet = status(gcs_bin, *lk)
    assert set(fleet) == {1, 2}, fleet
    assert not fleet[1]["armed"] and not fleet[2]["armed"]
    assert "vehicle 2: armed" in ok(run_gcs(gcs_bin, "arm", "--sysid", "2", *lk))
    fleet = status(gcs_bin, *lk)
    assert fleet[2]["armed"] and fleet[2]["mode"] == "HOLD"
    assert not fleet[1]["armed"] and fleet[1]["mode"] == "STANDBY", "vehicle 1 untouched"
    ok(run_gcs(gcs_bin, "arm", "--sysid", "1", *lk))
    ok(run_gcs(gcs_bin, "mode", "TRACK", "--sysid", "1", *lk))
    fleet = status(gcs_bin, *lk)
    assert fleet[1]["mode"] == "TRACK" and fleet[2]["mode"] == "HOLD"
    refused(run_gcs(gcs_bin, "disarm", "--sysid", "2", *lk), "refused by vehicle 2")
    ok(run_gcs(gcs_bin, "disarm", "--force", "--sysid", "2", *lk))
    fleet = status(gcs_bin, *lk)
    assert not fleet[2]["armed"] and fleet[1]["armed"]


def test_two_vehicles_on_two_links(vehicle, gcs_bin):  # noqa: F811
    v1 = vehicle()
    v2 = vehicle(extra=["--sysid", "2"])
    lk = ["--link", f"udpout:127.0.0.1:{v1.port}", "--link", f"udpout:127.0.0.1:{v2.port}"]
    check_fleet(gcs_bin, lk)


def test_two_vehicles_through_mavproxy(vehicle, gcs_bin, mavproxy_ready, tmp_path):  # noqa: F811
    v1 = vehicle()
    v2 = vehicle(extra=["--sysid", "2"])
    gcs_port = free_udp_port()
    log = tmp_path / "mavproxy.txt"
    with open(log, "wb") as out:
        router = subprocess.Popen(
            [sys.executable, "-m", "MAVProxy.mavproxy",
             "--master", f"udpout:127.0.0.1:{v1.port}",
             "--master", f"udpout:127.0.0.1:{v2.port}",
             "--out", f"udpout:127.0.0.1:{gcs_port}",
             "--daemon", "--non-interactive", "--default-modules=",
             "--state-basedir", str(tmp_path)],
            cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        )
    try:
        lk = ["--link", f"udpin:127.0.0.1:{gcs_port}", "--timeout", str(MAVPROXY_START_S)]
        check_fleet(gcs_bin, lk)
        assert router.poll() is None, log.read_text()
    finally:
        stop(router)
