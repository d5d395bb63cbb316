#!/usr/bin/env python3
"""The start of the `gravity` structure under a profile (docs/control.md §4.6): the given gains
with an adapted cos ε gravity regressor on the elevation law of `it2` and `t1`, where the
regressor's γ_g and the elevation law's fuzzy adaptation rate `gamma_scale` are the point of a
fixed grid with the lowest TRAINING objective (`heli-vehicle tune --budget 1`, which reports the
start's training J; the validation set and the Monte Carlo draws are never looked at). A new
adapted state shares the hover thrust with the fuzzy weights, so the two rates are chosen
together; the search of scripts/tune-all.sh then starts from this point.

Usage: scripts/gravity-start.py PROFILE IN.toml OUT.toml [BIN]
"""

import itertools
import math
import re
import subprocess
import sys
import tempfile

GAMMA_SCALE = [0.001, 0.003, 0.01, 0.03, 0.1]
GAMMA_G = [0.01, 0.03, 0.1, 0.3, 1.0]
CONTROLLERS = ("it2", "t1")


def with_gravity(text, controller, gamma_scale, gamma_g):
    """`text` with [controller.elevation]'s gamma_scale set and its gravity table set or added."""
    head = f"[{controller}.elevation]"
    start = text.index(head)
    end = text.find("\n[", start + len(head))
    end = len(text) if end < 0 else end + 1
    section = text[start:end]
    section = re.sub(r"(?m)^gamma_scale = .*$", f"gamma_scale = {gamma_scale!r}", section)
    text = text[:start] + section + text[end:]
    grav = f"[{controller}.elevation.gravity]"
    table = f'{grav}\nregressor = "cos"\ngamma = {gamma_g!r}\n'
    if grav in text:
        g0 = text.index(grav)
        g1 = text.find("\n[", g0 + len(grav))
        g1 = len(text) if g1 < 0 else g1 + 1
        return text[:g0] + table + "\n" + text[g1:]
    end = text.find("\n[", text.index(head) + len(head))
    end = len(text) if end < 0 else end + 1
    return text[:end] + "\n" + table + "\n" + text[end:]


def training_j(binary, profile, controller, text):
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as fh:
        fh.write(text)
        path = fh.name
    out = subprocess.run(
        [binary, "tune", "--controller", controller, "--profile", profile, "--budget", "1",
         "--gains", path],
        capture_output=True, text=True, check=True).stdout
    m = re.search(rf"# tune: controller={controller} profiles={profile} budget=1 .*?"
                  r"start=(\S+) .*?initial_objective=([0-9.eE+-]+)", out)
    if m is None:
        sys.exit(f"no tune record for {controller} in the output")
    # An unstable grid point makes `tune` start from the controller's defaults and report
    # theirs: such a point is not a candidate.
    return float(m.group(2)) if m.group(1) == "given" else math.inf


def main():
    if len(sys.argv) not in (4, 5):
        sys.exit(__doc__)
    profile, src, dst = sys.argv[1:4]
    binary = sys.argv[4] if len(sys.argv) == 5 else "target/release/heli-vehicle"
    with open(src, encoding="utf-8") as fh:
        text = fh.read()
    for c in CONTROLLERS:
        scored = []
        for gs, gg in itertools.product(GAMMA_SCALE, GAMMA_G):
            j = training_j(binary, profile, c, with_gravity(text, c, gs, gg))
            print(f"{c} gamma_scale={gs} gamma_g={gg} training J={j:.4f}", file=sys.stderr)
            scored.append((j, gs, gg))
        j, gs, gg = min(scored)
        print(f"{c}: start gamma_scale={gs} gamma_g={gg} (training J {j:.4f})", file=sys.stderr)
        text = with_gravity(text, c, gs, gg)
    with open(dst, "w", encoding="utf-8") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
