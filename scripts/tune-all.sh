#!/usr/bin/env bash
# Regenerates the checked-in tuned gains (vehicle/gains/<profile>.toml): every controller is
# tuned by the same procedure (vehicle/src/eval/tune.rs: one objective over a fixed training
# set, a held-out validation set reported) with the same effort per free gain and the same
# seed, under each built-in profile, one controller after the other, each starting from the
# file the previous one wrote (which starts as the checked-in file, so every search starts
# from the last tuned, stable point; the tuner falls back to the defaults when it is not).
# PER_GAIN=60 SEED=1 is what the checked-in files were made with (docs/control.md).
set -euo pipefail
cd "$(dirname "$0")/.."
PER_GAIN=${PER_GAIN:-60}
SEED=${SEED:-1}
cargo build --release --bin heli-vehicle
bin=target/release/heli-vehicle
for profile in paper rig; do
  out=vehicle/gains/$profile.toml
  tmp=$(mktemp)
  cp "$out" "$tmp"
  for c in it2 t1 pid adaptive asmc lqr; do
    "$bin" tune --controller "$c" --profile "$profile" --budget-per-gain "$PER_GAIN" \
      --seed "$SEED" --gains "$tmp" --out "$tmp.next"
    mv "$tmp.next" "$tmp"
  done
  mv "$tmp" "$out"
done
