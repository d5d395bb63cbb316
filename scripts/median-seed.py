#!/usr/bin/env python3
"""Compose a gains file from several tuning seeds: per controller, the gains of the seed whose
validation objective (the `validation=` of its `# tune:` record) is the median over the seeds
(for an even count, the lower of the two middle ones; equal objectives are ordered by file).

Usage: scripts/median-seed.py --out vehicle/gains/paper.toml vehicle/gains/seeds/paper-seed*.toml

The files are those `heli-vehicle tune` writes: `# tune:` records, then top-level TOML tables
`[it2.*]`, `[t1.*]`, `[pid.*]`, ... Every non-controller table (autopilot, reference,
estimator) must be the same in every file, since the tuner never changes them; the composed
file is checked by parsing it back.
"""

import argparse
import re
import sys
import tomllib

from heli_controllers import controllers

CONTROLLERS = controllers()
RECORD = "# tune: "


def records(text):
    """controller -> (record line, fields)"""
    out = {}
    for line in text.splitlines():
        if line.startswith(RECORD):
            fields = dict(kv.split("=", 1) for kv in line[len(RECORD):].split())
            out[fields["controller"]] = (line, fields)
    return out


def tables(text):
    """top-level table name -> its text (every [name] / [name.sub] block, in order)"""
    out = {}
    current = None
    for line in text.splitlines(keepends=True):
        m = re.match(r"^\[([A-Za-z0-9_]+)[.\]]", line)
        if m:
            current = m.group(1)
        if current is not None:
            out.setdefault(current, []).append(line)
    return {k: "".join(v) for k, v in out.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("files", nargs="+")
    args = ap.parse_args()
    texts = []
    for f in args.files:
        with open(f, encoding="utf-8") as fh:
            texts.append(fh.read())
    parsed = [tomllib.loads(t) for t in texts]
    recs = [records(t) for t in texts]
    blocks = [tables(t) for t in texts]
    for name in blocks[0]:
        if name not in CONTROLLERS and any(p.get(name) != parsed[0].get(name) for p in parsed):
            sys.exit(f"table [{name}] differs between the seed files: not one procedure")
    chosen = {}
    for c in CONTROLLERS:
        have = [(float(r[c][1]["validation"]), i) for i, r in enumerate(recs) if c in r]
        if len(have) != len(texts):
            sys.exit(f"{c}: a `# tune:` record is missing in some of {args.files}")
        have.sort()
        chosen[c] = have[(len(have) - 1) // 2][1]
    header = [
        "# Gains composed by scripts/median-seed.py from the tuning seeds of scripts/tune-all.sh:",
        "# per controller the seed whose validation objective is the median over the seeds.",
        "# seeds: " + " ".join(args.files),
    ]
    header += [recs[chosen[c]][c][0] for c in CONTROLLERS]
    body = []
    for name in blocks[0]:
        src = chosen.get(name, 0)
        body.append(blocks[src][name])
    text = "\n".join(header) + "\n\n" + "".join(body)
    back = tomllib.loads(text)
    for name in parsed[0]:
        if back.get(name) != parsed[chosen.get(name, 0)].get(name):
            sys.exit(f"composition lost table [{name}]")
    with open(args.out, "w", encoding="utf-8") as fh:
        fh.write(text)
    for c in CONTROLLERS:
        f = recs[chosen[c]][c][1]
        print(f"{args.out}: {c} from {args.files[chosen[c]]} (validation {f['validation']})")


if __name__ == "__main__":
    main()
