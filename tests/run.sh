#!/usr/bin/env bash
# End-to-end suite: makes tests/.venv (pinned pymavlink, pytest), builds the workspace's
# binaries, runs pytest against them on 127.0.0.1 with a per-test and a global time bound.
#
#   tests/run.sh [pytest args...]      e.g. tests/run.sh -k link -x
#
# Environment: PYTHON (default python3), E2E_TIMEOUT_S (whole suite, default 1800),
# E2E_TEST_TIMEOUT_S (one test, default 180), HELI_VEHICLE_BIN / HELI_GCS_BIN (use these
# binaries, no build).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/.." && pwd)"
venv="$here/.venv"
python="${PYTHON:-python3}"

if [[ ! -x "$venv/bin/python" ]]; then
    "$python" -m venv "$venv"
fi
# Reinstall only when the pins change (pip is slow even when everything is there).
stamp="$venv/.requirements.sha256"
want="$(cat "$here/requirements.txt" "$here/requirements-nodeps.txt" | sha256sum | cut -d' ' -f1)"
if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"
    # MAVProxy (the router of the fleet test) without its GUI dependencies.
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
        -r "$here/requirements-nodeps.txt"
    echo "$want" > "$stamp"
fi

# System tools the tests drive (tmux, socat, iproute2): installed or a loud failure.
"$repo/scripts/install-test-tools.sh"

# Build every binary once, here, outside any test's time bound, and hand the paths to the
# fixtures (a per-package `cargo build -p` inside a test can rebuild dependencies with other
# features and outlast the per-test timeout on a loaded machine). HELI_*_BIN set by the
# caller wins.
if [[ -z "${HELI_VEHICLE_BIN:-}" || -z "${HELI_GCS_BIN:-}" ]]; then
    (cd "$repo" && cargo build --bins)
fi
export HELI_VEHICLE_BIN="$(realpath "${HELI_VEHICLE_BIN:-$repo/target/debug/heli-vehicle}")"
export HELI_GCS_BIN="$(realpath "${HELI_GCS_BIN:-$repo/target/debug/heli-gcs}")"

cd "$here"
export MAVLINK20=1 MAVLINK_DIALECT=ardupilotmega
exec timeout --kill-after=30 "${E2E_TIMEOUT_S:-1800}" \
    "$venv/bin/python" -m pytest -p no:cacheprovider \
    --timeout="${E2E_TEST_TIMEOUT_S:-180}" -ra "$@"
