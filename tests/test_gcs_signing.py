"""heli-gcs verifying signatures on receive: with a key, unsigned or wrongly signed frames
claiming to be the vehicle are dropped and counted in its link quality, never shown as
telemetry; and `record` logs what the ground station sent as well as what it received."""

import json
import socket
import subprocess
import sys
import threading
import time

from conftest import free_udp_port, gcs
from gcs_util import gcs_bin, link, ok, refused, run_gcs, venv_script  # noqa: F401
from vehicle_util import LAND, mav

KEY = "5a" * 32


def key_file(tmp_path, name, hexkey):
    p = tmp_path / name
    p.write_text(hexkey + "\n")
    return p


def test_gcs_with_a_key_refuses_an_unsigned_vehicle_and_says_why(vehicle, gcs_bin, tmp_path):  # noqa: F811
    v = vehicle()  # not signing
    good = key_file(tmp_path, "k", KEY)
    err = refused(
        run_gcs(gcs_bin, "status", "--signing-key", good, "--timeout", "2", *link(v)),
        "no vehicle heard",
        "frames refused",
    )
    assert "--signing-key" in err


def test_spoofed_unsigned_heartbeats_are_counted_not_believed(vehicle, gcs_bin, tmp_path):  # noqa: F811
    v = vehicle(signing_key=KEY)
    good = key_file(tmp_path, "k", KEY)
    spoof_port = free_udp_port()
    stop = threading.Event()

    def spoof():
        # A stranger claiming to be vehicle 1/1, armed in LAND, unsigned.
        s = gcs(spoof_port, source_system=1, source_component=1)
        for _ in range(400):
            if stop.is_set():
                break
            s.mav.heartbeat_send(mav.MAV_TYPE_HELICOPTER, mav.MAV_AUTOPILOT_GENERIC,
                                 1 | 128, LAND, mav.MAV_STATE_ACTIVE)
            time.sleep(0.02)
        s.close()

    t = threading.Thread(target=spoof, daemon=True)
    t.start()
    try:
        out = ok(run_gcs(
            gcs_bin, "watch", "--json", "--duration", "3", "--every", "1", "--signing-key", good,
            *link(v), "--link", f"udpin:127.0.0.1:{spoof_port}",
        ))
    finally:
        stop.set()
        t.join(timeout=10)
    lines = [json.loads(line) for line in out.splitlines()]
    last = [r["vehicle"] for r in lines if "vehicle" in r and r["vehicle"]["sysid"] == 1][-1]
    assert last["mode"] == "STANDBY" and last["armed"] is False, last
    assert last["refused_unsigned"] >= 20, last
    assert last["refused_bad_signature"] == 0, last


def test_record_logs_sent_and_received_frames(vehicle, gcs_bin, tmp_path):  # noqa: F811
    v = vehicle(signing_key=KEY)
    good = key_file(tmp_path, "k", KEY)
    tlog = tmp_path / "both.tlog"
    out = ok(run_gcs(gcs_bin, "record", "--out", tlog, "--duration", "3", "--signing-key", good,
                     "--gcs-sysid", "250", *link(v)))
    assert "sent and received" in out
    dump = subprocess.run(
        [sys.executable, str(venv_script("mavlogdump.py")), "--types", "HEARTBEAT",
         "--show-source", str(tlog)],
        capture_output=True, text=True, timeout=120,
    )
    assert dump.returncode == 0, dump.stderr
    lines = [line for line in dump.stdout.splitlines() if "HEARTBEAT" in line]
    ours = [line for line in lines if "srcSystem=250" in line]
    theirs = [line for line in lines if "srcSystem=1 " in line or "srcSystem=1," in line]
    assert len(ours) >= 2, dump.stdout[-2000:]
    assert len(theirs) >= 2, dump.stdout[-2000:]
