#!/usr/bin/env bash
# `parsimony sketch` on a large scan (scheduler/sketch_tiled.h): a generated
# 8000 x 8000 line drawing (64 MP, an A3 page at 600 dpi) in tiles at 1 and
# 2 threads, wall time and peak RSS (/usr/bin/time -v), and whether the two
# SVGs are identical; then a 2 MP drawing tiled (--tile 1024, 2 x 2) against
# untiled: curves, control points, energy. Results: docs/BENCHMARKS.md.
#   scripts/bench/sketch_large.sh [OUT_DIR] [--untiled]
# --untiled also runs the 64 MP page as one tile (about 10 min, 2.6 GB).
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/sketch_large}
UNTILED=${2:-}
mkdir -p "$OUT"
scripts/setup.sh >/dev/null
BIN=build/scheduler/parsimony
GEN=build/tests/parsimony_make_drawing
peak() { grep "Maximum resident" "$1" | awk '{print $6}'; }
wall() { grep "Elapsed (wall" "$1" | awk '{print $8}'; }
field() { python3 -c "import json,sys;r=json.load(open(sys.argv[1]))['result'];print(r$2)" "$1"; }

# Many short curves of three pieces (a page of small drawings), 3 px wide.
$GEN "$OUT/page.png" --size 8000 --curves 4000 --length 600 --pieces 3 --separation 4 \
  --thickness 3 --seed 7 > "$OUT/page.gen.txt"
head -1 "$OUT/page.gen.txt"
$GEN "$OUT/d2.png" --size 1414 --curves 125 --length 600 --pieces 3 --separation 4 \
  --thickness 3 --seed 3 > "$OUT/d2.gen.txt"
head -1 "$OUT/d2.gen.txt"

echo "| run | threads | wall | peak RSS | initial segments | curves | control points | energy |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
row() {  # name threads extra-args...
  local name=$1 th=$2; shift 2
  /usr/bin/time -v $BIN sketch "$OUT/${name%%.*}.png" -o "$OUT/$name.$th.svg" \
    --report "$OUT/$name.$th.json" --threads "$th" --quiet "$@" 2> "$OUT/$name.$th.time" ||
    { cat "$OUT/$name.$th.time"; exit 1; }
  echo "| $name | $th | $(wall "$OUT/$name.$th.time") | $(peak "$OUT/$name.$th.time") KB |" \
    "$(field "$OUT/$name.$th.json" "['initial_segments']") |" \
    "$(field "$OUT/$name.$th.json" "['curves']") |" \
    "$(field "$OUT/$name.$th.json" "['control_points']") |" \
    "$(printf %.1f "$(field "$OUT/$name.$th.json" "['energy']['total']")") |"
}
row page.tiled 2
row page.tiled 1
cmp -s "$OUT/page.tiled.1.svg" "$OUT/page.tiled.2.svg" && echo "identical at 1 and 2 threads" ||
  echo "DIFFERENT at 1 and 2 threads"
[ "$UNTILED" = --untiled ] && row page.untiled 2 --tile 8000
row d2.untiled 2 --tile 2048
row d2.tiled 2 --tile 1024
