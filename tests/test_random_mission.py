"""Seeded random missions of NAV_ATTITUDE_TIME items flown by the default controller over
MAVLink (issue 7's target): elevation −5…25°, travel changes of 30–120°, 10 s per item. Every
item must be reached, and settled (elevation within 0.02 rad, travel within 0.035 rad) when its
time is up, i.e. before the next one starts; the pitch stays within 1.0 rad under `paper` and
inside the rig's ±32° stops with a margin under `rig` (see PITCH_LIMIT). Flown with a fixed seed
list, so a failure
replays exactly, at `--speed 20` rather than `max`: at lockstep speed the vehicle's clock runs so
far ahead of a Python ground station that the upload's item timeout (0.25 s of vehicle time,
5 retries) cancels the upload before the items arrive. Even at 20x that timeout is 75 ms of wall
time in all, which a loaded machine can outlast: the test then starts the upload again, as a
ground station does when the vehicle cancels one (at most UPLOAD_ATTEMPTS times)."""

import math
import random
import socket
import time

import pytest

from vehicle_util import HOLD, arm, attitude_item, command, connect, mav, upload, wait_mode

SEEDS = [1, 2, 3]
SPEED = 20
UPLOAD_ATTEMPTS = 5
ITEMS = 6
HOLD_S = 10.0
# Largest |pitch| allowed: issue 7's target, 1.0 rad under `paper`; under `rig` inside the ±32° =
# 0.5585 rad stops with the autopilot's margin: 0.9 of them (0.503 rad), the pitch command limit.
# (With the rig's 25-weight elevation law before the gravity term, seed 2 touched 0.552 rad: the
# elevation law dropped v1 to its floor and eq. 6 commanded the limit; docs/control.md §8.)
PITCH_LIMIT = {"paper": 1.0, "rig": 0.9 * 0.5585}
# Bands an item must be settled in when its time is up (issue 7's target, both profiles; the
# rig's seed 2 ended its climbs 0.022-0.031 rad low before the gravity term), rad.
ELEVATION_BAND = 0.02
TRAVEL_BAND = 0.035


def random_mission(seed):
    """(elevation °, travel °) of each item: elevation uniform in −5…25°, each travel change
    30–120° with a random sign (travel unwrapped)."""
    rng = random.Random(seed)
    travel, out = 0.0, []
    for _ in range(ITEMS):
        travel += rng.uniform(30.0, 120.0) * rng.choice((-1.0, 1.0))
        out.append((rng.uniform(-5.0, 25.0), travel))
    return out


def wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@pytest.mark.parametrize("profile", ["paper", "rig"])
@pytest.mark.parametrize("seed", SEEDS)
def test_random_mission_is_flown_item_by_item(vehicle, profile, seed):
    conn = connect(vehicle(speed=str(SPEED), extra=("--profile", profile)))
    # Fast-forwarded, the vehicle can outpace a Python reader: a large receive buffer keeps
    # MISSION_ITEM_REACHED and ATTITUDE from being dropped by the kernel.
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
    mission = random_mission(seed)
    items = [attitude_item(i, HOLD_S, e, t) for i, (e, t) in enumerate(mission)]
    acks = []
    for _ in range(UPLOAD_ATTEMPTS):
        acks.append(upload(conn, items))
        if acks[-1] is not None and acks[-1].type == mav.MAV_MISSION_ACCEPTED:
            break
        for _ in range(100_000):  # what the cancelled attempt left queued (bounded)
            if conn.recv_match(blocking=False) is None:
                break
    assert acks[-1] is not None and acks[-1].type == mav.MAV_MISSION_ACCEPTED, acks
    arm(conn)
    start = command(conn, mav.MAV_CMD_MISSION_START, 0, 0)
    assert start is not None and start.result == mav.MAV_RESULT_ACCEPTED, start
    # Read until the last item is reached: bounded by wall time and by message count.
    reached, last_att, max_pitch = [], None, 0.0
    deadline = time.monotonic() + ITEMS * HOLD_S / SPEED + 60.0
    for _ in range(2_000_000):
        if len(reached) == ITEMS or time.monotonic() > deadline:
            break
        m = conn.recv_match(type=["ATTITUDE", "MISSION_ITEM_REACHED"], blocking=True,
                            timeout=1.0)
        if m is None:
            continue
        if m.get_type() == "ATTITUDE":
            last_att = m
            max_pitch = max(max_pitch, abs(m.pitch))
        elif m.seq == len(reached):
            assert last_att is not None
            reached.append((m.seq, last_att))
    assert [s for s, _ in reached] == list(range(ITEMS)), f"reached {len(reached)}: {mission}"
    for (seq, att), (e, t) in zip(reached, mission):
        de = att.roll - math.radians(e)
        dt = wrap(att.yaw - math.radians(t))
        assert abs(de) < ELEVATION_BAND and abs(dt) < TRAVEL_BAND, (
            f"item {seq} ({e:.1f}°, {t:.1f}°) not settled when its time was up: "
            f"elevation off {de:+.4f} rad, travel off {dt:+.4f} rad; mission {mission}")
    assert max_pitch < PITCH_LIMIT[profile], f"|pitch| reached {max_pitch:.3f} rad"
    assert wait_mode(conn, HOLD, armed=True, timeout=10) is not None
