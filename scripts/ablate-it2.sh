#!/usr/bin/env bash
# The structure ablation of issue 7 (deliverable 4): the `it2` controller tuned by the one
# procedure (vehicle/src/eval/tune.rs, the same effort per free gain) in each structure
# variant of scripts/it2-variant.py, with the same seeds, from the same start
# (vehicle/gains/seeds/<profile>-start.toml with the variant switched on). Writes
# vehicle/gains/ablation/<variant>-<profile>-seed<S>.toml; scripts/seed-summary.py then
# prints each variant's training and validation objectives (docs/control.md §4.6).
#
#   PER_GAIN [60]  SEEDS [1 2 3 4 5]  PROFILES [paper rig]  VARIANTS [full diagonal no-gravity constant free-tau]
# (docs/control.md §4.6. The starts carry the cos ε gravity regressor since December 18, so
# `full` is the default structure with it and `gravity` equals `full`; `full` is also what
# scripts/tune-all.sh tunes first from the same start, so its it2 seeds are the same gains.)
set -euo pipefail
cd "$(dirname "$0")/.."
PER_GAIN=${PER_GAIN:-60}
SEEDS=${SEEDS:-1 2 3 4 5}
PROFILES=${PROFILES:-paper rig}
VARIANTS=${VARIANTS:-full diagonal no-gravity constant free-tau}
dir=vehicle/gains/ablation
mkdir -p "$dir"
cargo build --release --bin heli-vehicle
bin=target/release/heli-vehicle
for profile in $PROFILES; do
  start=vehicle/gains/seeds/$profile-start.toml
  [ -f "$start" ] || cp "vehicle/gains/$profile.toml" "$start"
  for variant in $VARIANTS; do
    vstart=$(mktemp)
    python3 scripts/it2-variant.py "$variant" "$start" "$vstart"
    for seed in $SEEDS; do
      "$bin" tune --controller it2 --profile "$profile" --budget-per-gain "$PER_GAIN" \
        --seed "$seed" --gains "$vstart" --out "$dir/$variant-$profile-seed$seed.toml"
    done
    rm -f "$vstart"
  done
done
