"""The controller names in CTRL_TYPE order, read from the vehicle binary: `heli-vehicle
controllers` prints ControllerKind::ALL, one name a line, so no script repeats the list.

Usage (from a script in scripts/, run from the repository root):
    from heli_controllers import BIN, controllers
"""

import os
import subprocess

BIN = os.environ.get("HELI_VEHICLE", "target/release/heli-vehicle")


def controllers(binary=BIN):
    """The names `binary controllers` lists (raises when the binary is missing or fails)."""
    out = subprocess.run([binary, "controllers"], check=True, capture_output=True, text=True)
    names = out.stdout.split()
    if not names:
        raise RuntimeError(f"{binary} controllers listed no controller")
    return names
