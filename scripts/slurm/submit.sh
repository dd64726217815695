#!/usr/bin/env bash
# Submits a raycurve run as a Slurm job array of SHARDS shards and the merge that waits for all of them:
#   scripts/slurm/submit.sh SHARDS DIR [run options but --shard and --out]...
#   e.g. scripts/slurm/submit.sh 16 reports/shards/thesis --sweep thesis --spacing 1
# The shards' reports go to DIR/shard-I.json, the merged one to DIR/merged.json, the jobs' logs to
# DIR/logs. Prints the two job ids ("array J, merge M"). sbatch options come from SBATCH_* variables
# (SBATCH_PARTITION, SBATCH_TIMELIMIT...) and RAYCURVE names the program (default: raycurve on PATH).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
[ $# -ge 2 ] || { echo "usage: $0 SHARDS DIR [run options]..." >&2; exit 2; }
shards=$1
dir=$2
shift 2
case "$shards" in '' | *[!0-9]*) echo "submit.sh: SHARDS '$shards' is not a count" >&2; exit 2 ;; esac
[ "$shards" -ge 1 ] || { echo "submit.sh: SHARDS must be at least 1" >&2; exit 2; }
for a in "$@"; do
  case "$a" in --shard | --shard=* | --out | --out=*) echo "submit.sh: $a is set per shard" >&2; exit 2 ;; esac
done
mkdir -p "$dir/logs"
dir=$(cd "$dir" && pwd)
export RAYCURVE_OUT="$dir" RAYCURVE_ARGS="$*"
array=$(sbatch --parsable --array="0-$((shards - 1))" --output="$dir/logs/shard-%a.log" "$here/run-shards.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:$array" --output="$dir/logs/merge.log" "$here/merge.sbatch")
echo "array $array, merge ${merge%%;*}: $dir/merged.json"
