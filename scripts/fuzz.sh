#!/usr/bin/env bash
# Fuzz campaign (docs/reliability.md): writes the seed corpus to fuzz/corpus/<target>/ and runs
# each libFuzzer target for SECONDS (default 150) at nice 10 on one core, with debug
# assertions (overflow checks) and no sanitizer (the code is safe Rust: no unsafe to check).
# Crashes land in fuzz/artifacts/<target>/, logs in fuzz/logs/<target>.log. Needs the nightly
# toolchain and `cargo install cargo-fuzz`.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-150}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(datagram params_protocol mission_protocol params_file mission_file)
fi
mkdir -p fuzz/logs
cargo run -q -p heli-fuzz-harness --bin make-seeds -- fuzz/corpus
status=0
for t in "${targets[@]}"; do
  echo "== $t ($secs s)"
  if ! nice -n 10 cargo +nightly fuzz run -a -s none "$t" "fuzz/corpus/$t" -- \
      -max_total_time="$secs" -print_final_stats=1 -rss_limit_mb=2048 -timeout=10 \
      > "fuzz/logs/$t.log" 2>&1; then
    echo "   CRASH: see fuzz/logs/$t.log and fuzz/artifacts/$t/"
    status=1
  fi
  grep -E "^#[0-9]+ +(INITED|DONE)|stat::number_of_executed_units|stat::peak_rss_mb" "fuzz/logs/$t.log" || true
done
exit $status
