"""Attitude arithmetic of the MAVLink messages, with no other import than math, so that the
golden-frame generator (protocol/tests/golden/make_golden.py) uses it as the tests do."""

import math


def quat(roll, pitch, yaw):
    """(w, x, y, z) of ZYX angles in radians."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
