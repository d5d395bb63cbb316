"""Seeded random missions of NAV_ATTITUDE_TIME items flown by the default controller over
MAVLink (issue 7's target): elevation −5…25°, travel changes of 30–120°, 10 s per item. Every
item must be reached, and settled (elevation within 0.02 rad, travel within 0.035 rad) when its
time is up, i.e. before the next one starts; the pitch stays within 1.0 rad under `paper` and
inside the rig's ±32° stops with margin under `rig`. Flown at `--speed max` with a fixed seed
list, so a failure replays exactly."""

import math
import random
import socket
import time

import pytest

from vehicle_util import HOLD, arm, attitude_item, command, connect, mav, upload, wait_mode

SEEDS = [1, 2, 3]
ITEMS = 6
HOLD_S = 10.0
RIG_STOP = math.radians(32.0)
PITCH_LIMIT = {"paper": 1.0, "rig": RIG_STOP - 0.03}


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
    conn = connect(vehicle(speed="max", extra=("--profile", profile)))
    # At lockstep speed the vehicle outpaces a Python reader: a large receive buffer keeps
    # MISSION_ITEM_REACHED and ATTITUDE from being dropped by the kernel.
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
    mission = random_mission(seed)
    items = [attitude_item(i, HOLD_S, e, t) for i, (e, t) in enumerate(mission)]
    ack = upload(conn, items)
    assert ack is not None and ack.type == mav.MAV_MISSION_ACCEPTED, ack
    arm(conn)
    start = command(conn, mav.MAV_CMD_MISSION_START, 0, 0)
    assert start is not None and start.result == mav.MAV_RESULT_ACCEPTED, start
    # Read until the last item is reached: bounded by wall time and by message count.
    reached, last_att, max_pitch = [], None, 0.0
    deadline = time.monotonic() + 120.0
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
        assert abs(de) < 0.02 and abs(dt) < 0.035, (
            f"item {seq} ({e:.1f}°, {t:.1f}°) not settled when its time was up: "
            f"elevation off {de:+.4f} rad, travel off {dt:+.4f} rad; mission {mission}")
    assert max_pitch < PITCH_LIMIT[profile], f"|pitch| reached {max_pitch:.3f} rad"
    assert wait_mode(conn, HOLD, armed=True, timeout=10) is not None
