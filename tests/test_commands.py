"""Commands and modes: exactly one COMMAND_ACK per command, retries not re-executed,
UNSUPPORTED for unknown ids, arming rules, refused transitions with a reason, legacy SET_MODE,
LAND down to rest and disarmed."""

from conftest import drain, heartbeats
from vehicle_util import (FORCE_DISARM, HOLD, LAND, MISSION, STANDBY, TRACK, arm, command,
                          connect, flying, mav, set_mode, statustexts, wait_mode, wait_msg,
                          wait_text)


def acks(msgs, cmd):
    return [m for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == cmd]


def test_arm_enters_hold_and_heartbeat_shows_it(vehicle):
    conn = connect(vehicle())
    with heartbeats(conn):
        arm(conn)
        hb = wait_mode(conn, HOLD, armed=True)
        assert hb is not None
        assert hb.base_mode == (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                                | mav.MAV_MODE_FLAG_SAFETY_ARMED)
        assert hb.system_status == mav.MAV_STATE_ACTIVE


def test_refused_transitions_say_why(vehicle):
    conn = connect(vehicle())
    with heartbeats(conn):
        for mode in (TRACK, MISSION, LAND):
            ack = set_mode(conn, mode)
            assert ack.result == mav.MAV_RESULT_DENIED, mode
        assert wait_text(conn, "arm first") is not None
        ack = set_mode(conn, 42)
        assert ack.result == mav.MAV_RESULT_DENIED
        arm(conn)
        assert set_mode(conn, MISSION).result == mav.MAV_RESULT_DENIED
        assert wait_text(conn, "no mission") is not None
        assert set_mode(conn, STANDBY).result == mav.MAV_RESULT_DENIED
        ack = command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
        assert ack.result == mav.MAV_RESULT_DENIED
        assert wait_text(conn, "DISARM refused") is not None
        assert wait_mode(conn, HOLD, armed=True) is not None
        ack = command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM)
        assert ack.result == mav.MAV_RESULT_ACCEPTED
        assert wait_mode(conn, STANDBY, armed=False) is not None


def test_one_ack_per_command_and_retries_run_once(vehicle):
    conn = connect(vehicle())
    with heartbeats(conn):
        drain(conn, 0.2)
        with conn.heli_lock:
            conn.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0,
                                       0, 0)
            conn.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 1, 0, 0, 0, 0,
                                       0, 0)
            conn.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 2, 1, 0, 0, 0, 0,
                                       0, 0)
        msgs = drain(conn, 1.5)
    got = acks(msgs, mav.MAV_CMD_COMPONENT_ARM_DISARM)
    assert len(got) == 3, "one ACK for each frame"
    assert all(a.result == mav.MAV_RESULT_ACCEPTED for a in got)
    assert all((a.target_system, a.target_component) == (255, 190) for a in got)
    assert statustexts(msgs).count("armed") == 1, "executed once"


def test_unknown_commands_are_unsupported(vehicle):
    conn = connect(vehicle())
    # 16 (NAV_WAYPOINT) is in the dialect but not for a helicopter; 31999 is in no dialect
    # (rust-mavlink cannot decode it at all) and must be answered from raw fields.
    for cmd in (mav.MAV_CMD_NAV_WAYPOINT, 31999, mav.MAV_CMD_GET_HOME_POSITION):
        ack = command(conn, cmd, 1, 2, 3)
        assert ack is not None, cmd
        assert ack.result == mav.MAV_RESULT_UNSUPPORTED, cmd
    # For another system: no answer at all.
    assert command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, target_system=77, timeout=1) is None
    assert wait_mode(conn, STANDBY, armed=False) is not None


def test_legacy_set_mode(vehicle):
    conn = connect(vehicle())
    with heartbeats(conn):
        arm(conn)
        with conn.heli_lock:
            conn.mav.set_mode_send(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, TRACK)
        ack = wait_msg(conn, "COMMAND_ACK", timeout=3, cond=lambda m: m.command == 11)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
        assert wait_mode(conn, TRACK, armed=True) is not None


def test_land_descends_to_rest_and_disarms(vehicle):
    speed = 10
    conn = connect(vehicle(speed=str(speed)))
    with flying(conn, speed, LAND):
        assert wait_mode(conn, LAND, armed=True) is not None
        # LAND_ELEV is -26 deg: a few simulated seconds down, 1 s still, then disarmed.
        assert wait_mode(conn, STANDBY, armed=False, timeout=10) is not None
        assert wait_text(conn, "landed", timeout=3) is not None, "LAND says why it disarmed"
        att = wait_msg(conn, "ATTITUDE", timeout=3)
    assert att.roll < -0.4, f"at rest low: {att.roll}"


KEY = "42" * 32


def setup_signing(conn, key_hex):
    import time as _time

    stamp = int((_time.time() - 1420070400) * 1e5)
    with conn.heli_lock:
        conn.mav.setup_signing_send(1, 1, list(bytes.fromhex(key_hex)), stamp)


def test_setup_signing_is_refused_armed_and_applies_disarmed(vehicle):
    from conftest import gcs

    v = vehicle()
    conn = connect(v)
    with heartbeats(conn):
        arm(conn)
        setup_signing(conn, KEY)
        assert wait_text(conn, "SETUP_SIGNING refused while armed") is not None
        # Still unsigned: commands work.
        ack = command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM)
        assert ack.result == mav.MAV_RESULT_ACCEPTED
        setup_signing(conn, KEY)
        assert wait_text(conn, "signing key set") is not None
        # From now on the unsigned station is not answered...
        assert command(conn, mav.MAV_CMD_REQUEST_MESSAGE, 148, timeout=1.5) is None
    # ...and a station with the key is.
    signed = gcs(v.port, source_system=254, signing_key=KEY, link_id=1)
    with heartbeats(signed):
        ack = command(signed, mav.MAV_CMD_REQUEST_MESSAGE, 148, timeout=5)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
        # An all-zero key turns signing off again.
        setup_signing(signed, "00" * 32)
        assert wait_text(signed, "signing disabled") is not None
    assert command(conn, mav.MAV_CMD_REQUEST_MESSAGE, 148, timeout=3) is not None
    assert KEY not in v.output()
