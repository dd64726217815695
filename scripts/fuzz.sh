#!/usr/bin/env bash
# Runs every libFuzzer target of the fuzz preset for a fixed time each, starting from its seed corpus in
# tests/fuzz/<target>/ (copied, so the checked-in corpora only change by hand). A crash, leak, sanitizer
# finding, timeout or out-of-memory fails the run and leaves the input under build/fuzz/findings/.
# usage: scripts/fuzz.sh [SECONDS_PER_TARGET (default 20)] [TARGET ...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(volume trace spec transfer cli report sim)
bin=build/fuzz/bin
mkdir -p build/fuzz/findings
status=0
for t in "${targets[@]}"; do
  work=build/fuzz/corpus/$t
  rm -rf "$work" && mkdir -p "$work" && cp tests/fuzz/"$t"/* "$work"/
  echo "fuzz: $t for ${seconds}s"
  if ! LSAN_OPTIONS=suppressions=fuzz/lsan.supp "$bin/raycurve-fuzz-$t" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=1024 \
      -timeout=10 -print_final_stats=0 -artifact_prefix=build/fuzz/findings/"$t"- "$work" \
      >build/fuzz/"$t".log 2>&1; then
    echo "fuzz: $t FAILED; the input is in build/fuzz/findings/, the log in build/fuzz/$t.log" >&2
    tail -40 build/fuzz/"$t".log >&2
    status=1
  else
    grep -E "^#[0-9]+.*DONE" build/fuzz/"$t".log | tail -1 || true
  fi
done
exit $status
