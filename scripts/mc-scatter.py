#!/usr/bin/env python3
"""SVG scatter of a Monte Carlo study's flown draws (`heli-vehicle montecarlo --draws`, JSON
lines on stdin) for one controller: x = the draw's hover thrust −G/L_a, y = the pitch that the
flight reference (its travel acceleration limit as the in-flight hover estimate scales it for
that plant) plus the draw's travel disturbance needs at the draw's trims: the draw's
`reference_pitch`, computed by the vehicle (eval/trim.rs, the reference test), not here. One
dot per draw coloured by its outcome; the dashed line is 0.9 of the pitch envelope, the
reference test's bound (draws above it are flown but not counted as feasible).

Usage: heli-vehicle montecarlo --runs 2000 --draws --controller it2 | \\
       scripts/mc-scatter.py --controller it2 --envelope 1.2 --title T > out.svg
"""

import argparse
import json
import math
import sys

COLOURS = {
    "converged": "#2b8a3e",
    "offset": "#74b816",
    "envelope_recovered": "#f08c00",
    "diverged": "#c92a2a",
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--controller", required=True)
    ap.add_argument("--envelope", type=float, required=True, help="pitch envelope, rad")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    pts = []
    for line in sys.stdin:
        d = json.loads(line)
        if d["controller"] != a.controller:
            continue
        need = d["reference_pitch"]
        if need is None:
            sys.exit("mc-scatter.py: the draws have no reference_pitch (gains flying the paper's reference?)")
        pts.append((d["hover_thrust"], min(need, math.pi / 2), d["outcome"]))
    w, h, m = 640, 420, 60
    xmax = max(8.0, max(p[0] for p in pts))
    x = lambda v: m + (w - 2 * m) * v / xmax
    y = lambda v: h - m - (h - 2 * m) * v / (math.pi / 2)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{w/2}" y="20" text-anchor="middle" font-size="14">{a.title}</text>',
           f'<line x1="{m}" y1="{h-m}" x2="{w-m}" y2="{h-m}" stroke="black"/>',
           f'<line x1="{m}" y1="{m}" x2="{m}" y2="{h-m}" stroke="black"/>']
    for t in range(0, int(xmax) + 1):
        out.append(f'<text x="{x(t)}" y="{h-m+16}" text-anchor="middle">{t}</text>')
    for t in [0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5]:
        out.append(f'<text x="{m-6}" y="{y(t)+4}" text-anchor="end">{t}</text>')
    out.append(f'<text x="{w/2}" y="{h-m+34}" text-anchor="middle">hover thrust of the draw −G/L_a, N (nominal 4.41)</text>')
    out.append(f'<text x="16" y="{h/2}" text-anchor="middle" transform="rotate(-90 16 {h/2})">pitch the reference + disturbance needs, rad</text>')
    lim = 0.9 * a.envelope
    out.append(f'<line x1="{m}" y1="{y(lim)}" x2="{w-m}" y2="{y(lim)}" stroke="#555" stroke-dasharray="6 4"/>')
    out.append(f'<text x="{w-m}" y="{y(lim)-6}" text-anchor="end" fill="#555">0.9 × pitch envelope</text>')
    # failures on top
    order = ["converged", "offset", "envelope_recovered", "diverged"]
    for o in order:
        for v1, need, oc in pts:
            if oc == o:
                out.append(f'<circle cx="{x(v1):.1f}" cy="{y(need):.1f}" r="2.5" fill="{COLOURS[o]}" fill-opacity="0.8"/>')
    for i, o in enumerate(order):
        n = sum(1 for p in pts if p[2] == o)
        out.append(f'<circle cx="{w-m-150}" cy="{m+14+16*i}" r="4" fill="{COLOURS[o]}"/>')
        out.append(f'<text x="{w-m-140}" y="{m+18+16*i}">{o.replace("_", " ")} ({n})</text>')
    out.append("</svg>")
    print("\n".join(out))


if __name__ == "__main__":
    main()
