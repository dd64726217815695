#!/usr/bin/env bash
#SBATCH --job-name=raycurve-shard
#SBATCH --cpus-per-task=1
#SBATCH --output=raycurve-shard-%A_%a.log
# One shard of a raycurve run per task of a job array (sbatch --array=0-N-1: N shards), each writing
# $RAYCURVE_OUT/shard-I.json. raycurve is exec'd, so that the SIGTERM Slurm sends at the time limit
# reaches it: it then writes the shard's finished experiments as a partial report and exits 143, which
# fails the task (an afterok merge then waits for a rerun; see docs/commands.md).
#   RAYCURVE       the program (default: raycurve on PATH)
#   RAYCURVE_ARGS  run's options but --shard and --out, e.g. "--sweep thesis --spacing 2" (default none)
#   RAYCURVE_OUT   the shards' directory (default reports/shards/<array job id>)
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?submit as an array: sbatch --array=0-N-1 run-shards.sbatch}"
out=${RAYCURVE_OUT:-reports/shards/$SLURM_ARRAY_JOB_ID}
mkdir -p "$out"
# shellcheck disable=SC2086  # RAYCURVE_ARGS is a list of options
exec "${RAYCURVE:-raycurve}" run ${RAYCURVE_ARGS:-} --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
     --out "$out/shard-$SLURM_ARRAY_TASK_ID.json"
