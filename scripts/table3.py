#!/usr/bin/env python3
"""Markdown tables of `heli-vehicle evaluate --json` (read on stdin): per scenario · profile row,
each controller's ζ_e with its ratio to `pid` in brackets and its outcome, then the same for ζ_c.

Usage: target/release/heli-vehicle evaluate --json | scripts/table3.py
"""

import json
import sys


def g(x):
    return "–" if x is None else f"{x:.3g}"


def outcome(r):
    if r["converged"]:
        return ""
    return " (offset)" if r["stable"] else " UNSTABLE"


def main():
    rows = json.load(sys.stdin)["rows"]
    # the binary's order (ControllerKind::ALL), as the rows list them
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    keys = []
    by = {}
    for r in rows:
        k = (r["scenario"], r["profile"])
        if k not in by:
            keys.append(k)
            by[k] = {}
        by[k][r["controller"]] = r
    for metric, ratio, title in [("zeta_e", "zeta_e_vs_pid", "ζ_e, rad²·s"), ("zeta_c", "zeta_c_vs_pid", "ζ_c, N²·s")]:
        print(f"\n{title} (in brackets: ÷ pid in the same run)\n")
        print("| scenario · profile | " + " | ".join(controllers) + " |")
        print("|---" * (len(controllers) + 1) + "|")
        for k in keys:
            cells = []
            for c in controllers:
                r = by[k].get(c)
                if r is None:
                    cells.append("")
                    continue
                cell = f"{g(r[metric])} ({g(r[ratio])})"
                if metric == "zeta_e":
                    cell += outcome(r)
                cells.append(cell)
            print(f"| {k[0]} · {k[1]} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
