"""`heli-gcs demo` in a pseudo-terminal (tmux): the live view shows the simulated vehicle's
telemetry changing, keys arm it and fly a setpoint, `q` quits cleanly (exit 0, terminal
restored) and the vehicle it started is stopped."""

import os
import re
import shutil
import subprocess
import time

import pytest

from gcs_util import gcs_bin  # noqa: F401

WIDTH, HEIGHT = 150, 45


def vehicle_pids():
    """Pids of demo vehicles (they push to a loopback udpout) now running."""
    out = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True, timeout=10)
    return {
        int(line.split()[0])
        for line in out.stdout.splitlines()
        if "heli-vehicle run --link udpout:127.0.0.1:" in line
    }


class Tmux:
    """A private tmux server (its own socket) holding one session."""

    def __init__(self, name):
        self.sock = name
        self.session = name

    def run(self, *args, check=True):
        return subprocess.run(
            ["tmux", "-L", self.sock, *args], capture_output=True, text=True, timeout=10,
            check=check,
        )

    def screen(self):
        return self.run("capture-pane", "-p", "-t", self.session).stdout

    def keys(self, *keys):
        for k in keys:
            self.run("send-keys", "-t", self.session, k)
            time.sleep(0.15)

    def wait_for(self, pattern, timeout=30.0):
        """The screen once `pattern` (regex) is on it; fails with the screen otherwise."""
        deadline = time.monotonic() + timeout
        screen = ""
        while time.monotonic() < deadline:
            screen = self.screen()
            if re.search(pattern, screen):
                return screen
            time.sleep(0.2)
        pytest.fail(f"{pattern!r} not on screen within {timeout} s:\n{screen}")


def vehicle_time(screen):
    m = re.search(r"vehicle t (\d+\.\d) s", screen)
    return float(m.group(1)) if m else None


def elevation(screen):
    m = re.search(r"ε elev\s+(-?\d+\.\d+)", screen)
    return float(m.group(1)) if m else None


@pytest.fixture(scope="module")
def tmux_required():
    """tmux drives the terminal: without it these tests fail loudly (CI installs it)."""
    if shutil.which("tmux") is None:
        pytest.fail("tmux is required for the heli-gcs demo tests: apt-get install tmux")


def test_demo_live_view_in_tmux(tmux_required, gcs_bin, vehicle_bin, tmp_path):  # noqa: F811
    before = vehicle_pids()
    exit_file = tmp_path / "exit.txt"
    tmux = Tmux(f"heli-gcs-test-{os.getpid()}")
    command = (
        f"HELI_VEHICLE_BIN={vehicle_bin} {gcs_bin} demo 2> {tmp_path / 'stderr.txt'}; "
        f"echo $? > {exit_file}; sleep 30"
    )
    tmux.run("new-session", "-d", "-s", tmux.session, "-x", str(WIDTH), "-y", str(HEIGHT), command)
    try:
        first = tmux.wait_for(r"Vehicle 1.*\n(.*\n)*.*vehicle t \d+\.\d s")
        assert "STANDBY" in first and "link ok" in first
        t0 = vehicle_time(first)
        deadline = time.monotonic() + 20
        later = tmux.screen()
        while time.monotonic() < deadline and not (vehicle_time(later) or -1.0) > t0:
            time.sleep(0.1)
            later = tmux.screen()
        assert (vehicle_time(later) or -1.0) > t0, "telemetry is live"
        tmux.keys("?")
        tmux.wait_for(r"nudge the elevation setpoint")
        tmux.keys("Escape")
        tmux.keys("a")
        tmux.wait_for(r"Arm vehicle 1\?")
        tmux.keys("y")
        tmux.wait_for(r"HOLD\s+ARMED")
        tmux.keys("m", "t")
        tmux.wait_for(r"TRACK\s+ARMED")
        tmux.keys(*["Up"] * 8)
        screen = tmux.wait_for(r"ε\* 8\.0°")
        # The helicopter climbs towards 8°: the elevation on screen changes with it.
        deadline = time.monotonic() + 20
        e = elevation(screen)
        while time.monotonic() < deadline and (e is None or e < 5.0):
            time.sleep(0.3)
            e = elevation(tmux.screen())
        assert e is not None and e > 5.0, tmux.screen()
        assert "mode TRACK" in tmux.screen(), "STATUSTEXT log pane"
        tmux.keys("q")
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not exit_file.exists():
            time.sleep(0.1)
        assert exit_file.exists(), tmux.screen()
        assert exit_file.read_text().strip() == "0", (tmp_path / "stderr.txt").read_text()
        assert "vehicle stopped" in (tmp_path / "stderr.txt").read_text()
        # Terminal restored: the alternate screen is gone (the view's frame is not shown).
        assert "Messages (STATUSTEXT)" not in tmux.screen()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and vehicle_pids() - before:
            time.sleep(0.1)
        assert not vehicle_pids() - before, "the demo's vehicle is stopped"
    finally:
        tmux.run("kill-server", check=False)


def test_demo_stops_its_vehicle_on_hangup(tmux_required, gcs_bin, vehicle_bin, tmp_path):  # noqa: F811
    before = vehicle_pids()
    tmux = Tmux(f"heli-gcs-hup-{os.getpid()}")
    tmux.run("new-session", "-d", "-s", tmux.session, "-x", str(WIDTH), "-y", str(HEIGHT),
             f"HELI_VEHICLE_BIN={vehicle_bin} {gcs_bin} demo")
    try:
        tmux.wait_for(r"vehicle t \d+\.\d s")
        assert vehicle_pids() - before, "the demo started a vehicle"
    finally:
        tmux.run("kill-server", check=False)  # SIGHUP to the demo
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and vehicle_pids() - before:
        time.sleep(0.1)
    assert not vehicle_pids() - before, "the demo's vehicle is stopped when its terminal goes"
