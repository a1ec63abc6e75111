#!/usr/bin/env bash
# Time of `parsimony dpp lines` on one core for the DRIVE retina size
# (565x584), on generated vessel trees and tile grids (the images of the
# quality test, tests/models/dpp/lines_test.cc). Target: under 20 s each.
# Results: docs/BENCHMARKS.md.
#   scripts/bench/lines.sh [OUT_DIR] [SEEDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/lines}
SEEDS=${2:-"1 2 3"}
BUILD=${BUILD:-build}
mkdir -p "$OUT"
BIN=$BUILD/scheduler/parsimony
MAKE=$BUILD/tests/parsimony_make_network
[ -x "$BIN" ] && [ -x "$MAKE" ] || { echo "build first: scripts/test.sh (or BUILD=dir)" >&2; exit 1; }
echo "| image | size | seconds (1 thread) | polylines | active edges | points |"
echo "| --- | --- | --- | --- | --- | --- |"
for kind in vessels tiles; do
  for seed in $SEEDS; do
    in="$OUT/$kind-$seed.png"
    $MAKE "$kind" "$in" --seed "$seed"
    size=$(python3 -c "import struct;d=open('$in','rb').read(24);print('%dx%d'%struct.unpack('>II',d[16:24]))")
    start=$(date +%s.%N)
    $BIN dpp lines "$in" -o "$OUT/$kind-$seed.svg" --threads 1 --quiet --report "$OUT/$kind-$seed.json"
    report="$OUT/$kind-$seed.json"
    end=$(date +%s.%N)
    python3 - "$kind-$seed" "$size" "$start" "$end" "$report" <<'PY'
import json, sys
name, size, start, end, report = sys.argv[1:]
r = json.load(open(report))["result"]
print(f"| {name} | {size} | {float(end) - float(start):.1f} | {r['polylines']} | {r['active_edges']} | {r['points']} |")
PY
  done
done
