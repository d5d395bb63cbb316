#!/usr/bin/env python3
"""Headline figures of every tuning seed, with their median and range (issue 7, deliverable 5).

Usage: scripts/seed-figures.py [--runs 500] [--json OUT.json] PROFILE:FILE...
  e.g. scripts/seed-figures.py paper:vehicle/gains/seeds/paper-seed{1,2,3,4,5}.toml

Per file (one seed: every controller tuned with that seed) it runs
  heli-vehicle evaluate --scenario nominal --profile P --gains FILE --json   (both references)
  heli-vehicle montecarlo --runs N --profile P --gains FILE --json
and reads the `# tune:` records. Per profile and controller it prints, over the seeds, the
median [min, max] of: training J, validation J, nominal ζ_e under the paper's reference and
under the flight reference, those ζ_e as ratios to `pid` in the same seed, and the Monte Carlo
stable share of feasible draws; and which comparisons with `pid` every seed agrees on.
"""

import argparse
import json
import statistics
import subprocess
import sys
from collections import defaultdict

from heli_controllers import BIN, controllers

CONTROLLERS = controllers()


def run(args):
    out = subprocess.run([BIN, *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def records(path):
    out = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("# tune: "):
                r = dict(kv.split("=", 1) for kv in line[8:].split())
                out[r["controller"]] = r
    return out


def figures(profile, path, runs):
    ev = run(["evaluate", "--scenario", "nominal", "--profile", profile, "--gains", path, "--json"])
    mc = run(["montecarlo", "--runs", str(runs), "--profile", profile, "--gains", path, "--json"])
    rec = records(path)
    f = defaultdict(dict)
    for row in ev["rows"]:
        key = "paper_ref" if row["profile"] == profile else "flight_ref"
        f[row["controller"]][f"zeta_e_{key}"] = row["zeta_e"]
        f[row["controller"]][f"ratio_{key}"] = row["zeta_e_vs_pid"]
        f[row["controller"]][f"converged_{key}"] = row["converged"]
    for s in mc["controllers"]:
        f[s["controller"]]["mc_stable_share"] = s["stable_share"]
        f[s["controller"]]["mc_feasible"] = s["feasible_runs"]
        f[s["controller"]]["mc_beyond_ref"] = f"{s['reference_limited_stable']}/{s['reference_limited_runs']}"
    for c, r in rec.items():
        f[c]["training_j"] = float(r["objective"])
        f[c]["validation_j"] = float(r["validation"])
        f[c]["seed"] = r["seed"]
    return dict(f)


def fmt(values, digits=3):
    v = [x for x in values if x is not None]
    if not v:
        return "-"
    return f"{statistics.median(v):.{digits}g} [{min(v):.{digits}g}, {max(v):.{digits}g}]"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=500)
    ap.add_argument("--json")
    ap.add_argument("items", nargs="+")
    a = ap.parse_args()
    data = defaultdict(list)
    for item in a.items:
        profile, path = item.split(":", 1)
        print(f"{profile}: {path}", file=sys.stderr)
        data[profile].append({"file": path, "figures": figures(profile, path, a.runs)})
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=1)
    cols = [
        ("training_j", "training J"),
        ("validation_j", "validation J"),
        ("zeta_e_paper_ref", "nominal ζ_e, paper ref."),
        ("ratio_paper_ref", "÷ pid"),
        ("zeta_e_flight_ref", "nominal ζ_e, flight ref."),
        ("ratio_flight_ref", "÷ pid"),
        ("mc_stable_share", "MC stable share"),
    ]
    for profile, seeds in data.items():
        print(f"\n{profile} ({len(seeds)} seeds): median [min, max] over the seeds\n")
        print("| controller | " + " | ".join(c[1] for c in cols) + " |")
        print("|---" * (len(cols) + 1) + "|")
        for c in CONTROLLERS:
            vals = [[s["figures"].get(c, {}).get(k) for s in seeds] for k, _ in cols]
            print(f"| {c} | " + " | ".join(fmt(v) for v in vals) + " |")
        print()
        for c in CONTROLLERS:
            if c == "pid":
                continue
            for key, what in [("ratio_paper_ref", "paper ref."), ("ratio_flight_ref", "flight ref.")]:
                r = [s["figures"][c][key] for s in seeds]
                verdict = "below pid in every seed" if all(x < 1 for x in r) else (
                    "above pid in every seed" if all(x > 1 for x in r) else "seeds disagree")
                print(f"- {c} nominal ζ_e ({what}): {verdict}")
            m = [s["figures"][c]["mc_stable_share"] - s["figures"]["pid"]["mc_stable_share"] for s in seeds]
            verdict = "above pid in every seed" if all(x > 0 for x in m) else (
                "below pid in every seed" if all(x < 0 for x in m) else "seeds disagree or tie")
            print(f"- {c} MC stable share: {verdict}")


if __name__ == "__main__":
    main()
