"""The vehicle over a real lossy network (issue 10): `heli-vehicle run` inside one network
namespace, pymavlink inside another, a veth pair between them impaired in the kernel
(tests/netns_util.py: tc netem, or netfilter loss and duplication where the kernel has no
netem). At 20 % loss each way, transfers retry the way a ground station does (bounded) and
must either complete or leave the old data intact, never neither; telemetry and set-points
keep flowing; a cut link triggers the GCS-loss failsafe on the vehicle clock and heartbeats
come back when it is restored.

Where namespaces cannot be made the module fails with one message; it is never skipped. Figures are printed (`-s`) and recorded in docs/reliability.md.
"""

import math
import os
import subprocess
import threading
import time

import pytest
from conftest import GCS_COMPONENT_ID, GCS_SYSTEM_ID, heartbeats, send_heartbeat, wait_heartbeat
from netns_util import VEHICLE_IP, Netns, require_netns
from proc_util import stop
from pymavlink import mavutil
from vehicle_util import (HOLD, TRACK, accepted, arm, attitude_item, command, send_setpoint,
                          set_mode, wait_mode, wait_msg, wait_text)

mav = mavutil.mavlink
PORT = 14560
LOSS, DUPLICATE, REORDER, DELAY_MS, JITTER_MS = 0.20, 0.05, 0.10, 20, 10
TRIES = int(os.environ.get("HELI_NETEM_TRIES", "8"))  # transfers per test (rates reported)
STEP_RETRIES = 5  # sends of one protocol step before the GCS gives up (as heli-gcs: 4-5)
STEP_TIMEOUT_S = 0.6
SETTLE_S = 0.5  # longer than the slow HTB class holds a frame at these rates
READ_ROUNDS = 3  # read-backs that verify a set: rounds of STEP_RETRIES + 1 sends


@pytest.fixture(scope="module")
def net(vehicle_bin, run_supported, tmp_path_factory):
    """The namespace pair with a vehicle at 10.77.0.1:14560 (speed 1); torn down after."""
    require_netns()
    n = Netns()
    workdir = tmp_path_factory.mktemp("netem")
    out, err = open(workdir / "stdout.txt", "wb"), open(workdir / "stderr.txt", "wb")
    proc = subprocess.Popen(
        n.exec_prefix() + [str(vehicle_bin), "run", "--link", f"udpin:{VEHICLE_IP}:{PORT}",
                           "--speed", "1", "--params", str(workdir / "params.toml")],
        stdout=out, stderr=err, stdin=subprocess.DEVNULL)
    n.proc, n.workdir = proc, workdir
    try:
        yield n
    finally:
        stop(proc)
        out.close()
        err.close()
        n.close()


def connect(net):
    """A pymavlink GCS in the GCS namespace that has heard the vehicle (clean link)."""
    net.clear()
    conn = net.in_gcs_ns(lambda: mavutil.mavlink_connection(
        f"udpout:{VEHICLE_IP}:{PORT}", source_system=GCS_SYSTEM_ID,
        source_component=GCS_COMPONENT_ID, dialect="ardupilotmega"))
    conn.heli_lock = threading.Lock()
    assert net.proc.poll() is None, (net.workdir / "stderr.txt").read_text()
    assert wait_heartbeat(conn, timeout=15) is not None, "no heartbeat over the clean veth"
    return conn


def lossy(net):
    net.impair(LOSS, duplicate=DUPLICATE, reorder=REORDER, delay_ms=DELAY_MS, jitter_ms=JITTER_MS)
    print(f"\n[netem] {net.impairment}")


def drain(conn, seconds=0.3):
    """Read and drop what arrives for `seconds` (bounded)."""
    end = time.monotonic() + seconds
    for _ in range(10_000):
        if time.monotonic() >= end:
            return
        conn.recv_match(blocking=True, timeout=0.05)


def upload(conn, items):
    """A GCS's upload: each step (COUNT, each item) resent after STEP_TIMEOUT_S without an
    answer, at most STEP_RETRIES times; returns the MISSION_ACK type or None (gave up)."""
    def send_count():
        with conn.heli_lock:
            conn.mav.mission_count_send(1, 1, len(items), mav.MAV_MISSION_TYPE_MISSION)

    def send_item(seq):
        it = items[seq]
        with conn.heli_lock:
            conn.mav.mission_item_int_send(1, 1, seq, it["frame"], it["command"], 0, 1, it["p1"],
                                           it["p2"], it["p3"], it["p4"], 0, 0, 0.0,
                                           mav.MAV_MISSION_TYPE_MISSION)

    last = send_count
    silent = 0
    for _ in range(20 * len(items) + 20):
        m = wait_msg(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                     timeout=STEP_TIMEOUT_S,
                     cond=lambda m: m.mission_type == mav.MAV_MISSION_TYPE_MISSION)
        if m is None:
            silent += 1
            if silent > STEP_RETRIES:
                return None
            last()
            continue
        silent = 0
        if m.get_type() == "MISSION_ACK":
            return m.type
        if 0 <= m.seq < len(items):
            last = (lambda s: lambda: send_item(s))(m.seq)
            last()
    return None


def retry(conn, send, msg_type, cond):
    """Send, wait STEP_TIMEOUT_S for the answer, at most STEP_RETRIES + 1 sends."""
    for _ in range(STEP_RETRIES + 1):
        send()
        m = wait_msg(conn, msg_type, timeout=STEP_TIMEOUT_S, cond=cond)
        if m is not None:
            return m
    return None


def download(conn):
    """The stored mission as (command, p1, p2, p4) tuples, retrying each step; None if a step
    failed every retry."""
    def req_list():
        with conn.heli_lock:
            conn.mav.mission_request_list_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)

    count = retry(conn, req_list, "MISSION_COUNT",
                  lambda m: m.mission_type == mav.MAV_MISSION_TYPE_MISSION)
    if count is None:
        return None
    items = []
    for seq in range(count.count):
        def req(s=seq):
            with conn.heli_lock:
                conn.mav.mission_request_int_send(1, 1, s, mav.MAV_MISSION_TYPE_MISSION)
        it = retry(conn, req, "MISSION_ITEM_INT", lambda m, s=seq: m.seq == s)
        if it is None:
            return None
        items.append((it.command, round(it.param1, 3), round(it.param2, 3), round(it.param4, 3)))
    with conn.heli_lock:
        conn.mav.mission_ack_send(1, 1, mav.MAV_MISSION_ACCEPTED, mav.MAV_MISSION_TYPE_MISSION)
    return items


def as_tuples(items):
    return [(it["command"], round(it["p1"], 3), round(it["p2"], 3), round(it["p4"], 3))
            for it in items]


def test_mission_transfer_through_20_percent_loss_completes_or_keeps_the_old(net):
    conn = connect(net)
    old = [attitude_item(0, 30.0, 5.0, 0.0), attitude_item(1, 30.0, 8.0, 10.0)]
    assert upload(conn, old) == mav.MAV_MISSION_ACCEPTED, "clean-link upload"
    stored = as_tuples(old)
    lossy(net)
    ups = downs = 0
    fails = []
    with heartbeats(conn, period=0.5):
        for k in range(TRIES):
            new = [attitude_item(i, 10.0 + k + i, 3.0 + 0.5 * i, 5.0 * i) for i in range(5)]
            ack = upload(conn, new)
            got = download(conn)
            through = got is not None
            if not through:  # download failed every retry: ask again on a clean link
                net.clear()
                drain(conn)
                got = download(conn)
                lossy(net)
            downs += through
            assert got is not None, "download failed on a clean link"
            if ack == mav.MAV_MISSION_ACCEPTED:
                ups += 1
                assert got == as_tuples(new), f"try {k}: ACCEPTED but stored {got}"
                stored = got
            else:
                # No ACCEPTED heard: the upload failed (old mission kept) or only its ACK was
                # lost (new mission stored); anything else is a corrupted mission.
                assert got in (stored, as_tuples(new)), f"try {k}: ack {ack}, stored {got}"
                outcome = "old mission kept" if got == stored else "new stored, its ACK lost"
                fails.append(f"try {k}: ack {ack}, {outcome}")
                stored = got
    print(f"[netem] mission: {ups}/{TRIES} uploads ACCEPTED, {downs}/{TRIES} downloads through "
          f"the loss; not ACCEPTED: {fails or 'none'}; {net.impairment}")
    assert ups >= TRIES // 2, f"only {ups}/{TRIES} uploads got through 5 retries per step"


def test_param_set_through_20_percent_loss_is_acknowledged_or_keeps_the_old(net):
    conn = connect(net)
    name = "FS_GCS_TIMEOUT"
    lossy(net)
    acked = stale = 0

    def read():
        # The test's instrument, not the transfer under test: a read that 6 sends could not get
        # through 20 % loss each way (about 1 in 450 reads, ~2 % of runs) is asked again, up to
        # READ_ROUNDS times, so the verdict is about the sets.
        def send():
            with conn.heli_lock:
                conn.mav.param_request_read_send(1, 1, name.encode(), -1)
        for _ in range(READ_ROUNDS):
            m = retry(conn, send, "PARAM_VALUE", lambda m: m.param_id == name)
            if m is not None:
                return m
        return None

    with heartbeats(conn, period=0.5):
        before = read()
        assert before is not None, "PARAM_REQUEST_READ unanswered through 18 sends"
        old = before.param_value
        for k in range(TRIES):
            want = 5.0 + (k + 1) % 2  # alternates 6, 5, 6 …
            # Let the last exchange's delayed copies land first: the parameter protocol has no
            # sequence numbers, so a reordered copy of the previous PARAM_SET arriving after
            # this one would undo it (a GCS at human pace has this pause anyway).
            drain(conn, SETTLE_S)

            def send(w=want):
                with conn.heli_lock:
                    conn.mav.param_set_send(1, 1, name.encode(), w, mav.MAV_PARAM_TYPE_REAL32)
            ack = retry(conn, send, "PARAM_VALUE",
                        lambda m, w=want: m.param_id == name and math.isclose(m.param_value, w))
            now = read()
            assert now is not None, "PARAM_REQUEST_READ unanswered through 18 sends"
            if ack is not None:
                acked += 1
                if not math.isclose(now.param_value, want):
                    # A reordered, older PARAM_VALUE can answer the read (the protocol has no
                    # sequence numbers): read again once everything in flight has landed.
                    # Still the other value then means a stale PARAM_SET really reverted it.
                    stale += 1
                    drain(conn, 1.0)
                    now = read()
                    assert now is not None and math.isclose(now.param_value, want), \
                        f"try {k}: set {want} acknowledged by {ack}, reads {now} after 1 s"
            else:
                assert any(math.isclose(now.param_value, v) for v in (old, want)), now
            old = now.param_value
    print(f"[netem] params: {acked}/{TRIES} sets acknowledged, {stale} first read-backs stale; "
          f"{net.impairment}")
    assert acked >= TRIES // 2


def test_telemetry_and_setpoints_keep_flowing_through_20_percent_loss(net):
    conn = connect(net)
    arm(conn)
    assert accepted(set_mode(conn, TRACK))
    lossy(net)
    target_elev, target_trav = 8.0, 15.0
    seen, dup, late, sent = set(), 0, 0, 0
    first = last = None
    end = time.monotonic() + 8.0
    next_send = 0.0
    for _ in range(100_000):
        now = time.monotonic()
        if now >= end:
            break
        if now >= next_send:  # set-points at 20 Hz, heartbeats at 4 Hz
            send_setpoint(conn, target_elev, target_trav)
            sent += 1
            if sent % 5 == 0:
                send_heartbeat(conn)
            next_send = now + 0.05
        m = conn.recv_match(type=["ATTITUDE", "HEARTBEAT"], blocking=True, timeout=0.02)
        if m is None:
            continue
        if m.get_type() == "HEARTBEAT":
            assert m.get_srcSystem() != 1 or m.custom_mode == TRACK, "left TRACK under loss"
            continue
        if m.time_boot_ms in seen:
            dup += 1
            continue
        late += bool(seen) and m.time_boot_ms < max(seen)
        seen.add(m.time_boot_ms)
        first = first or m
        last = m
    assert first is not None and last is not first, "no ATTITUDE through the loss"
    span = (last.time_boot_ms - first.time_boot_ms) / 1000.0
    rate = (len(seen) - 1) / span
    # SR_ATTITUDE is 20 Hz: 20 % loss leaves about 16 Hz of distinct messages.
    print(f"[netem] telemetry: {len(seen)} distinct ATTITUDE over {span:.1f} s of vehicle time "
          f"= {rate:.1f} Hz (20 Hz sent, {1 - rate / 20:.0%} lost), {dup} duplicates, "
          f"{late} overtaken; "
          f"{sent} set-points sent; {net.impairment}")
    assert 20 * (1 - LOSS) * 0.7 <= rate <= 20 * 1.05, f"ATTITUDE at {rate:.1f} Hz"
    # The set-points got through: the vehicle heads for the target (elevation up from rest).
    elev = math.degrees(last.roll)
    assert elev > 2.0, f"elevation {elev:.1f}° after 8 s towards {target_elev}°"
    net.clear()
    assert accepted(command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196))


def test_cut_link_triggers_the_gcs_loss_failsafe_on_time_and_heartbeats_return(net):
    conn = connect(net)
    timeout_s = 2.0

    def set_param(name, value):
        def send():
            with conn.heli_lock:
                conn.mav.param_set_send(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32)
        return retry(conn, send, "PARAM_VALUE", lambda m: m.param_id == name)

    assert math.isclose(set_param("FS_GCS_TIMEOUT", timeout_s).param_value, timeout_s)
    assert math.isclose(set_param("FS_GCS_ACTION", 1).param_value, 1)
    with heartbeats(conn, period=0.25):
        arm(conn)
        assert accepted(set_mode(conn, TRACK))
        assert wait_mode(conn, TRACK, armed=True, timeout=3) is not None
        time.sleep(0.5)
        drain(conn, 0.3)  # what is queued now predates the cut
        net.cut_uplink()  # the vehicle hears nothing; we still hear it, to time the failsafe
        t_cut = time.monotonic()
        before = wait_msg(conn, "ATTITUDE", timeout=2)
        assert before is not None
        text = wait_text(conn, "failsafe", timeout=timeout_s + 5)
        assert text is not None, "no failsafe STATUSTEXT after the uplink was cut"
        after = wait_msg(conn, "ATTITUDE", timeout=2)
        assert after is not None
        # `before` left the vehicle within one ATTITUDE period (0.05 s) after the cut, and the
        # last heartbeat it heard went out at most 0.25 s (our period) before the cut.
        elapsed = (after.time_boot_ms - before.time_boot_ms) / 1000.0
        print(f"[netem] failsafe: fired {elapsed:.2f} s of vehicle time after the cut "
              f"(FS_GCS_TIMEOUT {timeout_s} s), {time.monotonic() - t_cut:.2f} s wall")
        assert timeout_s - 0.35 <= elapsed <= timeout_s + 0.25, f"fired after {elapsed:.2f} s"
        hb = wait_mode(conn, HOLD, armed=True, timeout=3)
        assert hb is not None and hb.system_status == mav.MAV_STATE_CRITICAL
        net.impair(1.0)  # now both directions: nothing at all arrives
        drain(conn, 0.2)
        assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=2.5) is None, \
            f"heard the vehicle through a cut link ({net.impairment})"
        net.clear()  # restored: heartbeats come back and the vehicle hears ours
        back = wait_msg(conn, "HEARTBEAT", timeout=5, cond=lambda m: m.get_srcSystem() == 1)
        assert back is not None, "no heartbeat after the link was restored"
        assert wait_text(conn, "regained", timeout=5) is not None
        hb = wait_msg(conn, "HEARTBEAT", timeout=3, cond=lambda m: m.get_srcSystem() == 1
                      and m.system_status != mav.MAV_STATE_CRITICAL)
        assert hb is not None and hb.custom_mode == HOLD, hb
    assert accepted(command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196))
