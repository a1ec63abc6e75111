#!/usr/bin/env bash
# A Slurm array job that splits one batch over N tasks:
#   sbatch --array=0-7 scripts/slurm/batch_array.sbatch sketch /data/scans /data/out
# Each task takes the inputs whose sorted index i has i % N == task id
# (`--shard auto` reads SLURM_ARRAY_TASK_ID, _MIN and _COUNT), writes its own
# journal (out/journal.shard-I-of-N.jsonl) and can be resubmitted after a
# crash: what its journal records is skipped. Use a contiguous array
# (0-(N-1)); a task that finds no SLURM_ARRAY_* variables stops with an error.
#SBATCH --job-name=parsimony
#SBATCH --cpus-per-task=2
#SBATCH --output=parsimony-%A_%a.log
set -euo pipefail
COMMAND=${1:?command (sketch, check)}
INPUT=${2:?input directory}
OUTPUT=${3:?output directory}
shift 3
# Slurm runs a spooled copy of this script: find the binary from the
# submission directory (the repository root), or set PARSIMONY_BIN.
BIN=${PARSIMONY_BIN:-${SLURM_SUBMIT_DIR:-.}/build/scheduler/parsimony}
exec "$BIN" batch "$COMMAND" "$INPUT" -o "$OUTPUT" --shard auto \
  --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet "$@"
