#!/usr/bin/env python3
"""Golden MAVLink frames made by pymavlink, for parity tests of heli-protocol's parser.

Writes frames.txt beside this script: one frame per line as `name hex`, `#` lines are
comments. The field values used here are repeated in protocol/tests/golden.rs, which decodes
every frame with our code and checks them. Everything is deterministic (fixed sequence numbers
and a fixed signing timestamp), so re-running the script reproduces the file byte for byte.

Run with the test venv:  MAVLINK20=1 tests/.venv/bin/python protocol/tests/golden/make_golden.py
"""

import os
import sys

os.environ["MAVLINK20"] = "1"  # before pymavlink is imported

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../../tests"))
from attitude import quat as quat_from_euler  # noqa: E402 (the tests' own quaternion)
from pymavlink.dialects.v10 import ardupilotmega as v1  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as v2  # noqa: E402

# The signing key of the fixture (not a secret: test data only) and its fixed timestamp.
SIGNING_KEY_HEX = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f"
SIGNING_TIMESTAMP = 312_000_000_000_000 // 10  # 10 µs units since 2015-01-01
SIGNING_LINK_ID = 3
UNKNOWN_COMMAND = 60123  # not a MAV_CMD of ardupilotmega (checked in golden.rs)


def link(version, sysid, compid):
    mav = version.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    return mav


def frames():
    out = []
    vehicle = link(v2, 1, 1)
    gcs = link(v2, 255, 190)

    def add(name, mav, msg, seq):
        mav.seq = seq
        out.append((name, bytes(msg.pack(mav))))

    add("heartbeat", vehicle,
        v2.MAVLink_heartbeat_message(type=4, autopilot=0, base_mode=129, custom_mode=2,
                                     system_status=4, mavlink_version=3), 7)
    add("attitude", vehicle,
        v2.MAVLink_attitude_message(time_boot_ms=123456, roll=0.25, pitch=-0.125, yaw=3.0,
                                    rollspeed=0.5, pitchspeed=-0.5, yawspeed=1.5), 8)
    add("command_long_arm", gcs,
        v2.MAVLink_command_long_message(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0), 9)
    add("command_long_unknown", gcs,
        v2.MAVLink_command_long_message(1, 1, UNKNOWN_COMMAND, 2, 1.5, 0, 0, 0, 0, 0, 0), 10)
    add("command_int_unknown_broadcast", gcs,
        v2.MAVLink_command_int_message(0, 0, 0, UNKNOWN_COMMAND, 0, 0, 0, 0, 0, 0, 0, 0, 0), 11)
    add("param_set", gcs,
        v2.MAVLink_param_set_message(1, 1, b"ELEV_KP", 2.5, 9), 12)
    add("mission_item_int_attitude_time", gcs,
        v2.MAVLink_mission_item_int_message(1, 1, 0, 2, 42703, 0, 1, 5.0, 20.0, 0.0, 90.0,
                                            0, 0, 0.0, 0), 13)
    q = quat_from_euler(0.2, 0.0, 0.5)
    add("set_attitude_target", gcs,
        v2.MAVLink_set_attitude_target_message(1000, 1, 1, 71, q, 0.0, 0.0, 0.0, 0.0), 14)

    gcs_v1 = link(v1, 255, 190)
    add("heartbeat_v1", gcs_v1,
        v1.MAVLink_heartbeat_message(type=6, autopilot=8, base_mode=0, custom_mode=0,
                                     system_status=4, mavlink_version=3), 15)

    signer = link(v2, 255, 190)
    signer.signing.secret_key = bytes.fromhex(SIGNING_KEY_HEX)
    signer.signing.link_id = SIGNING_LINK_ID
    signer.signing.timestamp = SIGNING_TIMESTAMP
    signer.signing.sign_outgoing = True
    arm = v2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    add("signed_command_long", signer, arm, 16)
    # The same frame as pymavlink sends it unsigned: what a .tlog must hold for the frame above.
    add("signed_command_long_stripped", gcs,
        v2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), 16)
    return out


def check(data):
    """Every frame must parse back with pymavlink itself (signed one with the key)."""
    for name, raw in data:
        mod = v1 if raw[0] == 0xFE else v2
        mav = mod.MAVLink(None)
        if name == "signed_command_long":
            mav.signing.secret_key = bytes.fromhex(SIGNING_KEY_HEX)
        msgs = mav.parse_buffer(raw)
        assert msgs and len(msgs) == 1, name
        if name.startswith("command_") and "unknown" in name:
            assert msgs[0].command == UNKNOWN_COMMAND, name


def main():
    data = frames()
    check(data)
    here = os.path.dirname(os.path.abspath(__file__))
    lines = [
        "# Golden frames made by make_golden.py with pymavlink (MAVLINK20=1, ardupilotmega).",
        f"# signing key {SIGNING_KEY_HEX}, link id {SIGNING_LINK_ID}, "
        f"timestamp {SIGNING_TIMESTAMP}",
    ]
    lines += [f"{name} {raw.hex()}" for name, raw in data]
    with open(os.path.join(here, "frames.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {len(data)} frames", file=sys.stderr)


if __name__ == "__main__":
    main()
