#!/usr/bin/env python3
"""Median and range over tuning seeds of the objectives recorded in gains files.

Usage: scripts/seed-summary.py [--controller C] FILE...

Files are grouped by their name with `-seed<N>` removed (vehicle/gains/ablation/gravity-paper-seed3.toml
belongs to `gravity-paper`); per group and controller it prints the number of seeds and the
training and validation objective J (the `objective=` and `validation=` of the `# tune:`
record) as median [min, max], and the seed with the median validation J.
"""

import argparse
import re
import statistics
from collections import defaultdict

RECORD = "# tune: "


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--controller", action="append")
    ap.add_argument("files", nargs="+")
    args = ap.parse_args()
    groups = defaultdict(lambda: defaultdict(list))
    for f in args.files:
        name = re.sub(r"-seed\d+", "", f.rsplit("/", 1)[-1].removesuffix(".toml"))
        with open(f, encoding="utf-8") as fh:
            for line in fh:
                if not line.startswith(RECORD):
                    continue
                r = dict(kv.split("=", 1) for kv in line[len(RECORD):].split())
                if args.controller and r["controller"] not in args.controller:
                    continue
                groups[name][r["controller"]].append(
                    (float(r["validation"]), float(r["objective"]), r["seed"], r["start"])
                )
    print("| group | controller | seeds | training J median [min, max] | validation J median [min, max] | median seed |")
    print("|---|---|---|---|---|---|")
    for name in sorted(groups):
        for c, rows in groups[name].items():
            rows.sort()
            v = [r[0] for r in rows]
            t = [r[1] for r in rows]
            med = rows[(len(rows) - 1) // 2]
            print(
                f"| {name} | {c} | {len(rows)} | {statistics.median(t):.3f} [{min(t):.3f}, {max(t):.3f}] "
                f"| {statistics.median(v):.3f} [{min(v):.3f}, {max(v):.3f}] | {med[2]} |"
            )


if __name__ == "__main__":
    main()
