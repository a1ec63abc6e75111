#!/usr/bin/env bash
# Sets up, builds, and runs the whole test suite (unit, integration and
# quality labels) on all cores.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
JOBS=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j"$JOBS" "$@"
