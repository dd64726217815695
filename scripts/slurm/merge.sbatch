#!/usr/bin/env bash
#SBATCH --job-name=raycurve-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=raycurve-merge-%j.log
# Joins the shards' reports in $RAYCURVE_OUT into $RAYCURVE_OUT/merged.json; submitted to run after the
# array (--dependency=afterok:<array job id>; submit.sh does both). merge refuses shards of different
# runs, naming the field; a missing shard makes the merged report partial.
#   RAYCURVE      the program (default: raycurve on PATH)
#   RAYCURVE_OUT  the shards' directory
set -euo pipefail
: "${RAYCURVE_OUT:?names the directory of the shards}"
exec "${RAYCURVE:-raycurve}" merge --out "$RAYCURVE_OUT/merged.json" "$RAYCURVE_OUT"/shard-*.json
