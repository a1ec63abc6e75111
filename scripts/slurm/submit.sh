#!/usr/bin/env bash
# Submits one `parsimony batch` as a Slurm array job, one shard per task.
# `submit.sh --help` for usage.
set -euo pipefail

usage() {
  cat <<'EOF'
usage: scripts/slurm/submit.sh INPUT OUTDIR [--tasks N] [--cpus C] [--time T] [--wait]
                               -- COMMAND [options]
  e.g. scripts/slurm/submit.sh scans/ out/ --tasks 8 -- sketch --lambda 0.5

Writes OUTDIR/slurm/parsimony.sbatch, an array job of N tasks (--array=0-(N-1)),
each running
  parsimony batch COMMAND INPUT -o OUTDIR --shard $SLURM_ARRAY_TASK_ID/N --threads $SLURM_CPUS_PER_TASK
                  --progress json [options]
so task I takes share I of N of the inputs and writes OUTDIR/journal.shard-I-of-N.jsonl,
and submits it with sbatch.

  --tasks N   array tasks, shards (default 4)
  --cpus C    CPUs per task, given to --threads (default 1)
  --time T    time limit per task, in sbatch's format (e.g. 2:00:00; default: the partition's)
  --wait      return when every task has ended, with the job's exit code (the highest task's)
  -h, --help  this text

Paths are made absolute: INPUT, OUTDIR and the binary (PARSIMONY_BIN, or this
repository's build/scheduler/parsimony) must be visible at the same paths on the
compute nodes; paths in the options are relative to the directory you submit
from (the tasks start there). Other sbatch settings come from its environment variables
(SBATCH_PARTITION, SBATCH_ACCOUNT, ...). Logs: OUTDIR/slurm/JOBID_TASK.log.
To resume after a crash or a time limit, run the same command again (or
`sbatch OUTDIR/slurm/parsimony.sbatch`): each task skips what its journal records.
Then `parsimony merge OUTDIR` joins the shards' journals and reports what is missing.
EOF
}

die() {
  echo "submit.sh: $*" >&2
  exit 2
}

positional=()
tasks=4
cpus=1
time_limit=""
wait=0
while [ $# -gt 0 ]; do
  case "$1" in
    -h | --help) usage; exit 0 ;;
    --tasks) [ $# -ge 2 ] || die "--tasks needs a value"; tasks=$2; shift 2 ;;
    --tasks=*) tasks=${1#*=}; shift ;;
    --cpus) [ $# -ge 2 ] || die "--cpus needs a value"; cpus=$2; shift 2 ;;
    --cpus=*) cpus=${1#*=}; shift ;;
    --time) [ $# -ge 2 ] || die "--time needs a value"; time_limit=$2; shift 2 ;;
    --time=*) time_limit=${1#*=}; shift ;;
    --wait) wait=1; shift ;;
    --) shift; break ;;
    -*) die "unknown option '$1' (options for parsimony go after --; see --help)" ;;
    *) positional+=("$1"); shift ;;
  esac
done
[ ${#positional[@]} -eq 2 ] ||
  die "expected INPUT and OUTDIR before --, got ${#positional[@]} argument(s) (see --help)"
[ $# -ge 1 ] || die "no command after -- (e.g. -- sketch --lambda 0.5; see --help)"
command=$1
shift
# No leading zeros: Slurm and the shard journal names read N as decimal.
[[ "$tasks" =~ ^[1-9][0-9]*$ ]] || die "--tasks $tasks: must be a whole number >= 1"
[[ "$cpus" =~ ^[1-9][0-9]*$ ]] || die "--cpus $cpus: must be a whole number >= 1"

input=${positional[0]}
outdir=${positional[1]}
[ -e "$input" ] || die "input '$input' does not exist"
command -v sbatch > /dev/null ||
  die "sbatch not found: run this on a Slurm submit host (Debian: apt-get install slurm-client)"
bin=${PARSIMONY_BIN:-$(dirname "$0")/../../build/scheduler/parsimony}
[ -x "$bin" ] ||
  die "parsimony binary '$bin' not found: build it (cmake --build build) or set PARSIMONY_BIN"

mkdir -p "$outdir/slurm"
input=$(realpath "$input")
outdir=$(realpath "$outdir")
bin=$(realpath "$bin")

# Shard I of N lives in journal.shard-I-of-N.jsonl: with another N the tasks
# would start over beside the old journals, and merge would count both.
for j in "$outdir"/journal.shard-*-of-*.jsonl; do
  [ -e "$j" ] || continue
  n=${j##*-of-}
  n=${n%.jsonl}
  [ "$n" = "$tasks" ] ||
    die "$outdir holds the journals of a $n-task run: resume it with --tasks $n, or use another OUTDIR"
done

script=$outdir/slurm/parsimony.sbatch
{
  echo '#!/usr/bin/env bash'
  echo "# Written by scripts/slurm/submit.sh; \`sbatch $script\` resumes the batch."
  echo "#SBATCH --job-name=parsimony-$command"
  echo "#SBATCH --array=0-$((tasks - 1))"
  echo "#SBATCH --cpus-per-task=$cpus"
  [ -n "$time_limit" ] && echo "#SBATCH --time=$time_limit"
  echo "#SBATCH --output=$outdir/slurm/%A_%a.log"
  echo 'set -euo pipefail'
  # The shard count is written in, not read from SLURM_ARRAY_TASK_COUNT:
  # resubmitting only the tasks that died (`sbatch --array=2,5 ...`) must
  # still run shards 2/N and 5/N. %q: the options reach parsimony exactly
  # as they were typed here.
  printf 'exec %q batch %q %q -o %q --shard "$SLURM_ARRAY_TASK_ID/%d" --threads "$SLURM_CPUS_PER_TASK" --progress json' \
    "$bin" "$command" "$input" "$outdir" "$tasks"
  [ $# -gt 0 ] && printf ' %q' "$@"
  echo
} > "$script"

follow() {
  echo "follow:  squeue -j $1"
  echo "logs:    $outdir/slurm/${1}_<task>.log"
  echo "merge:   $bin merge $outdir    (when the tasks are done)"
}

if [ "$wait" -eq 0 ]; then
  job=$(sbatch --parsable "$script")
  job=${job%%;*}  # --parsable prints ID;CLUSTER on a federation
  echo "submitted job $job: $tasks tasks of '$command' ($script)"
  follow "$job"
  exit 0
fi

# sbatch --wait prints the id at submission and exits at the end: read the
# id as it comes so that the user can follow the job while we wait.
rc=""
job=""
while IFS= read -r line; do
  case "$line" in
    "sbatch exit "*) rc=${line#sbatch exit } ;;
    *)
      job=${line%%;*}
      echo "submitted job $job: $tasks tasks of '$command' ($script); waiting"
      follow "$job"
      ;;
  esac
done < <(
  status=0
  sbatch --parsable --wait "$script" || status=$?
  echo "sbatch exit $status"
)
[ -n "$job" ] && echo "job $job ended with exit code $rc"
exit "$rc"
