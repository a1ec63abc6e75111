#!/usr/bin/env bash
# Ends, junctions and corners of `parsimony sketch` and `parsimony dpp
# sketch` against the 34 keypoints of Puhachov et al. 2021's example
# (../shared/data/sketch/polyvector-flow/inputs/example.{png,pts}; their
# vectorizer's input, so approximate truth), matched within 1 % and 3 % of
# the image height (scripts/bench/keypoints.py says how nodes are
# classified). Prints a markdown table; overlays (truth circles, found
# crosses; red ends, green junctions, blue corners) in OUT.
#   scripts/bench/keypoints.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/keypoints}
DATA=../shared/data/sketch/polyvector-flow/inputs
[ -f "$DATA/example.pts" ] || { echo "keypoints.sh: needs ../shared/data" >&2; exit 2; }
scripts/setup.sh >/dev/null
mkdir -p "$OUT"
BIN=build/scheduler/parsimony
PY=/usr/bin/python3
$BIN sketch "$DATA/example.png" -o "$OUT/sketch.svg" --threads 1 --quiet
$BIN dpp sketch "$DATA/example.png" -o "$OUT/dpp_sketch.svg" --threads 1 --quiet
echo "| command | curves | radius | ends P / R | junctions P / R | corners P / R | all P / R |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
for tool in sketch dpp_sketch; do
  for frac in 0.01 0.03; do
    $PY scripts/bench/keypoints.py "$OUT/$tool.svg" "$DATA/example.pts" --radius-frac $frac \
      --overlay "$DATA/example.png" "$OUT/$tool.png" | $PY -c "
import json, sys
r = json.load(sys.stdin)
def pr(k):
    v = r[k]
    f = lambda x: '-' if x is None else '%.2f' % x
    return '%s / %s (%d found, %d true)' % (f(v['precision']), f(v['recall']), v['found'], v['true'])
print('| %s | %d | %.1f px (%s %%) | %s | %s | %s | %s |' % ('$tool'.replace('_', ' '), r['curves'],
      r['radius_px'], '%g' % (100 * $frac), pr('ends'), pr('junctions'), pr('corners'), pr('all')))
"
  done
done
