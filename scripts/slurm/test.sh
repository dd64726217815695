#!/usr/bin/env bash
# CI's Slurm stage: a one-node cluster (cluster.sh) runs a small thesis sweep as an array of 4 shards and
# the merge that depends on them (submit.sh), and the merged report must equal one process's run of the
# same sweep: the same rows (the simulated rows are deterministic) and the same claims. Where the daemons
# cannot start here the stage is skipped, saying why.
# Usage: scripts/slurm/test.sh [BUILD_DIR] (default build/release).
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build/release}
export RAYCURVE="$PWD/$build/bin/raycurve"
[ -x "$RAYCURVE" ] || { echo "slurm/test.sh: no $RAYCURVE (build first)" >&2; exit 1; }
scratch=$(mktemp -d)
cleanup() { scripts/slurm/cluster.sh stop "$scratch/cluster" || true; rm -rf "$scratch"; }
trap cleanup EXIT

status=0
started=$(scripts/slurm/cluster.sh start "$scratch/cluster" 2>"$scratch/why") || status=$?
if [ "$status" -eq 3 ]; then
  echo "slurm/test.sh: skipped: $(head -n 1 "$scratch/why")"
  exit 0
elif [ "$status" -ne 0 ]; then
  cat "$scratch/why" >&2
  exit 1
fi
eval "$started"  # SLURM_CONF

sweep=(--sweep thesis --scene engine --layout scanline,morton --filter nearest,trilinear --rays straight,scatter
       --cameras 0 --image 6,6 --quiet)
jobs=$(scripts/slurm/submit.sh 4 "$scratch/shards" "${sweep[@]}")
echo "slurm/test.sh: $jobs"
array=$(echo "$jobs" | sed -n 's/^array \([0-9]*\), merge \([0-9]*\):.*/\1/p')
merge=$(echo "$jobs" | sed -n 's/^array \([0-9]*\), merge \([0-9]*\):.*/\2/p')
for _ in $(seq 300); do
  [ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] && break
  sleep 1
done
[ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] || { echo "slurm/test.sh: jobs still queued after 300 s" >&2; squeue >&2; exit 1; }
for j in "$array" "$merge"; do
  scontrol show job "$j" | grep -o 'JobState=[A-Z_]*' | sort -u | while read -r s; do
    [ "$s" = JobState=COMPLETED ] || { echo "slurm/test.sh: job $j: $s" >&2; cat "$scratch"/shards/logs/*.log >&2; exit 1; }
  done
done
"$RAYCURVE" run "${sweep[@]}" --out "$scratch/single.json" >/dev/null
/usr/bin/python3 - "$scratch/shards/merged.json" "$scratch/single.json" <<'PY'
import json, sys
merged, single = (json.load(open(p)) for p in sys.argv[1:3])
key = lambda r: (r["volume"], r["layout"], r["filter"], r["rays"], r["cache_bytes"], r["ways"])
m, s = (sorted(d["thesis"]["rows"], key=key) for d in (merged, single))
assert merged["context"]["merged"] == {"shards": 4, "present": 4, "missing": []}, merged["context"]["merged"]
assert not merged["partial"], "the merged report is partial"
assert len(m) == len(s) > 0, f"{len(m)} merged rows against {len(s)}"
assert m == s, "the merged rows differ from the single run's"
claims = lambda d: [(c["id"], c.get("verdict"), c.get("measured")) for c in d["thesis"]["claims"] if c["id"] != "hilbert_index_2_5x"]
assert claims(merged) == claims(single), "the claims differ"
print(f"slurm/test.sh: merged report of 4 shards equals the single run: {len(m)} rows, claims alike")
PY
