#!/usr/bin/env bash
# Regenerates the checked-in tuned gains (vehicle/gains/<profile>.toml) from several tuning
# seeds (issue 7, deliverable 5). Every controller is tuned by the same procedure
# (vehicle/src/eval/tune.rs: one objective over a fixed training set, a held-out validation
# set reported) with the same effort per free gain, under each built-in profile, once per
# seed. Every seed starts from the same fixed file, vehicle/gains/seeds/<profile>-start.toml
# (the gains the previous retune checked in; the rig's of December 18 with the gravity structure
# switched on by scripts/gravity-start.py), and writes vehicle/gains/seeds/<profile>-seed<S>.toml;
# within one seed the controllers are tuned one after the other, each from the file the
# previous one wrote (a controller's search only changes its own gains, so the order matters
# only for `t1`, which may start from the `it2` gains as type-1; see docs/control.md §8).
# Then scripts/median-seed.py writes vehicle/gains/<profile>.toml with, per controller, the
# gains of the seed whose validation objective is the median over the seeds.
#
#   PER_GAIN  evaluations per free gain (effort rule)            [60]
#   SEEDS     tuning seeds                                       [1 2 3 4 5]
#   PROFILES  profiles                                           [paper rig]
#   CONTROLLERS controllers, in tuning order           [all: `heli-vehicle controllers`]
#   TUNE=0    skip the tuning, only pick the median seeds from the existing seed files
#   RESUME=1  start each seed from its existing seed file (to tune CONTROLLERS into it; the
#             same result as one chained run, since a search only changes its own gains)
#
# The defaults (PER_GAIN=60, seeds 1-5) are what the checked-in files of both profiles were made
# with (December 24; about 15 minutes per profile on two cores with two seed groups at a time,
# about 17 minutes for both profiles run side by side).
set -euo pipefail
cd "$(dirname "$0")/.."
PER_GAIN=${PER_GAIN:-60}
SEEDS=${SEEDS:-1 2 3 4 5}
PROFILES=${PROFILES:-paper rig}
TUNE=${TUNE:-1}
RESUME=${RESUME:-0}
dir=vehicle/gains/seeds
mkdir -p "$dir"
if [ "$TUNE" != 0 ]; then
  cargo build --release --bin heli-vehicle
fi
bin=target/release/heli-vehicle
CONTROLLERS=${CONTROLLERS:-$("$bin" controllers)}
for profile in $PROFILES; do
  start=$dir/$profile-start.toml
  [ -f "$start" ] || cp "vehicle/gains/$profile.toml" "$start"
  files=()
  for seed in $SEEDS; do
    out=$dir/$profile-seed$seed.toml
    files+=("$out")
    [ "$TUNE" != 0 ] || continue
    tmp=$(mktemp)
    if [ "$RESUME" != 0 ] && [ -f "$out" ]; then cp "$out" "$tmp"; else cp "$start" "$tmp"; fi
    for c in $CONTROLLERS; do
      "$bin" tune --controller "$c" --profile "$profile" --budget-per-gain "$PER_GAIN" \
        --seed "$seed" --gains "$tmp" --out "$tmp.next"
      mv "$tmp.next" "$tmp"
    done
    mv "$tmp" "$out"
  done
  python3 scripts/median-seed.py --out "vehicle/gains/$profile.toml" "${files[@]}"
done
