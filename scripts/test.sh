#!/usr/bin/env bash
# Sets up, builds, and runs the whole test suite (unit, integration and
# quality labels) on all cores; then builds the CLI again with
# AddressSanitizer and UBSan in build-sanitize/ and runs the safety cases
# there (label sanitize). Arguments go to the first ctest and skip the
# sanitized stage: scripts/test.sh -L unit
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
JOBS=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j"$JOBS" "$@"
[ $# -gt 0 ] && exit 0

# -O1 keeps the sanitized build quick; only the CLI, the safety test and
# the clipart CLI test.
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE=-O1 \
  -DPARSIMONY_SANITIZE=address,undefined > /dev/null
cmake --build build-sanitize -j"$JOBS" --target parsimony safety_test clipart_cli_test
ctest --test-dir build-sanitize --output-on-failure -L sanitize
