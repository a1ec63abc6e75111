#!/usr/bin/env bash
# The main job: runs parsimony on every image in examples/ into out/.
# Sets up and builds first (quick when done already). Rerunning resumes:
# inputs already in out/<command>/journal.jsonl are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BIN=build/scheduler/parsimony
mkdir -p out
# Every example, loaded as the models load it and written normalized.
"$BIN" batch check examples/ -o out/check "$@"
echo "run: results in out/"
