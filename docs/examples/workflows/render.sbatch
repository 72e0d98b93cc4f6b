#!/bin/bash
#SBATCH --job-name=tracevol-render
#SBATCH --cpus-per-task=8
#SBATCH --time=01:00:00
# A render as one step of a larger batch job: one node, no chain, the artifact cache on the
# node's local disk. Usage: sbatch render.sbatch SPEC.json OUT_DIR (tracevol on PATH).
set -euo pipefail
spec=${1:?usage: sbatch render.sbatch SPEC.json OUT_DIR}
out=${2:?usage: sbatch render.sbatch SPEC.json OUT_DIR}
tracevol render "$spec" --out "$out" --quiet \
    --cache-dir "${TMPDIR:-/tmp}/tracevol-cache-$SLURM_JOB_ID" \
    --threads "${SLURM_CPUS_PER_TASK:-1}"
