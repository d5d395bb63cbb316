#!/usr/bin/env python3
"""Write a gains file whose `it2` (and with --t1 also `t1`) controller has one of the structure
options of issue 7's ablation (docs/control.md §4.6) switched on, everything else unchanged.

Variants:
  full      unchanged: the 25-weight rule table (the default)
  diagonal  the 7-level table Table 2's seven-entry Γ implies (`rules = "diagonal"`)
  gravity   an adapted cos ε gravity regressor on the elevation law (`[*.elevation.gravity]`)
  constant  an adapted constant bias on the elevation law
  no-gravity  no gravity regressor (drops the one a start has)
  free-tau  eq. 21's A tuned on its own (`free_error_dynamics = true` on every axis)

Usage: scripts/it2-variant.py VARIANT IN.toml OUT.toml [--t1]
"""

import re
import sys
import tomllib

AXES = ("elevation", "pitch", "travel")
VARIANTS = ("full", "diagonal", "gravity", "constant", "no-gravity", "free-tau")


def transform(text, variant, controllers):
    """The gains file `text` with `variant` applied to `controllers`. A start that already has
    a gravity regressor (the gains since December 18) keeps it for `gravity`, has it switched
    to the constant form for `constant` and dropped for `no-gravity`."""
    has_gravity = {
        c: re.search(rf"^\[{c}\.elevation\.gravity\]", text, re.M) is not None
        for c in controllers
    }
    out = []
    current = None
    in_gravity = False
    for line in text.splitlines(keepends=True):
        m = re.match(r"^\[([a-z0-9_]+)\.([a-z]+)(\.gravity)?\]\s*$", line)
        if m:
            current = (m.group(1), m.group(2))
            in_gravity = m.group(3) is not None and current[0] in controllers
        elif line.startswith("["):
            current, in_gravity = None, False
        if in_gravity:
            if variant == "no-gravity":
                continue
            if variant == "constant" and line.startswith("regressor = "):
                line = 'regressor = "constant"\n'
            out.append(line)
            continue
        ours = current is not None and current[0] in controllers and current[1] in AXES
        if ours and variant == "diagonal" and line.startswith("rules = "):
            line = 'rules = "diagonal"\n'
        out.append(line)
        if ours and line.startswith("rules = "):
            if variant == "free-tau":
                out.append("free_error_dynamics = true\n")
            if (
                variant in ("gravity", "constant")
                and current[1] == "elevation"
                and not has_gravity[current[0]]
            ):
                regressor = "cos" if variant == "gravity" else "constant"
                out.append(
                    f"\n[{current[0]}.elevation.gravity]\nregressor = \"{regressor}\"\ngamma = 1.0\n"
                )
    return "".join(out)


def main():
    args = [a for a in sys.argv[1:] if a != "--t1"]
    if len(args) != 3 or args[0] not in VARIANTS:
        sys.exit(__doc__)
    variant, src, dst = args
    controllers = ("it2", "t1") if "--t1" in sys.argv else ("it2",)
    with open(src, encoding="utf-8") as fh:
        text = transform(fh.read(), variant, controllers)
    g = tomllib.loads(text)
    for c in controllers:
        for a in AXES:
            ax = g[c][a]
            grav = ax.get("gravity", {}).get("regressor")
            ok = {
                "full": True,
                "diagonal": ax["rules"] == "diagonal",
                "free-tau": ax.get("free_error_dynamics") is True,
                "gravity": grav == ("cos" if a == "elevation" else None),
                "constant": grav == ("constant" if a == "elevation" else None),
                "no-gravity": grav is None,
            }[variant]
            if not ok:
                sys.exit(f"{src}: could not apply {variant} to [{c}.{a}]")
    with open(dst, "w", encoding="utf-8") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
