#!/usr/bin/env bash
# Sketch benchmark (docs/BENCHMARKS.md): time per image on one core, 2
# tempering replicas on 2 threads against 1 chain on 1 thread at equal wall
# time, and potrace side by side (time, curves, control points).
#   scripts/bench/sketch.sh [OUT_DIR]        (default out/bench/sketch)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/sketch}
mkdir -p "$OUT"
scripts/setup.sh >/dev/null
command -v potrace >/dev/null || { apt-get install -y -qq potrace >/dev/null; }
BIN=build/scheduler/parsimony
GEN=build/tests/parsimony_make_drawing

now() { date +%s.%N; }
count_potrace() {  # curves (path segments) and control points of a potrace SVG
  python3 - "$1" <<'PY'
import re, sys
d = " ".join(re.findall(r'd="([^"]*)"', open(sys.argv[1]).read()))
tokens = re.findall(r'[MmLlCcZz]|-?[0-9.]+', d)
curves = points = 0
cmd = None
nums = 0
for t in tokens:
    if t.isalpha():
        cmd = t; nums = 0
        continue
    nums += 1
    if cmd in 'Cc' and nums % 6 == 0: curves += 1; points += 3
    if cmd in 'Ll' and nums % 2 == 0: curves += 1; points += 1
    if cmd in 'Mm' and nums == 2: points += 1
print(curves, points)
PY
}

echo "| drawing | size | initial segments | parsimony 1 core (s) | curves | control points | potrace (s) | potrace curves | potrace control points |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for spec in "clean 1024 70 3 1 1 1 14" "thick 1024 40 10 1 2 1 14" "sketchy 1024 50 1 3 3 1 14" "dense 1024 300 2 1 1 3 3"; do
  set -- $spec
  name=$1; size=$2; curves=$3; thick=$4; strokes=$5; seed=$6; pieces=$7; sep=$8
  png="$OUT/$name.png"
  $GEN "$png" --size "$size" --curves "$curves" --thickness "$thick" --strokes "$strokes" --seed "$seed" \
    --pieces "$pieces" --separation "$sep" \
    --pbm "$OUT/$name.pbm" >/dev/null
  t0=$(now)
  $BIN sketch "$png" -o "$OUT/$name.svg" --report "$OUT/$name.json" --threads 1 --chains 1 --quiet
  t1=$(now)
  read -r segs ncurves cps < <(python3 -c "import json;r=json.load(open('$OUT/$name.json'))['result'];print(r['initial_segments'],r['curves'],r['control_points'])")
  # potrace reads the same drawing as PBM, thresholded at 50 % like its default.
  t2=$(now)
  potrace -s -o "$OUT/$name.potrace.svg" "$OUT/$name.pbm"
  t3=$(now)
  read -r pcurves pcps < <(count_potrace "$OUT/$name.potrace.svg")
  printf "| %s | %s | %s | %.2f | %s | %s | %.2f | %s | %s |\n" "$name" "${size}x${size}" "$segs" \
    "$(echo "$t1 - $t0" | bc)" "$ncurves" "$cps" "$(echo "$t3 - $t2" | bc)" "$pcurves" "$pcps"
done

echo
echo "Equal wall time (--max-seconds: each run anneals over its budget): 1 chain on 1 thread vs"
echo "2 replicas on 2 threads, best energy (lower is better), mean over seeds 1-3"
echo
echo "| budget | 1 chain | 2 replicas | replicas / chain | swap acceptance |"
echo "| --- | --- | --- | --- | --- |"
png="$OUT/dense.png"
for budget in 1 2 4; do
  for seed in 1 2 3; do
    $BIN sketch "$png" -o "$OUT/pt1.svg" --report "$OUT/pt1_$seed.json" --threads 1 --chains 1 --max-seconds $budget --seed $seed --quiet
    $BIN sketch "$png" -o "$OUT/pt2.svg" --report "$OUT/pt2_$seed.json" --threads 2 --chains 2 --max-seconds $budget --seed $seed --quiet
  done
  python3 - "$OUT" "$budget" <<'PY'
import json, sys
out, budget = sys.argv[1], sys.argv[2]
one = [json.load(open(f"{out}/pt1_{s}.json"))["result"] for s in (1, 2, 3)]
two = [json.load(open(f"{out}/pt2_{s}.json"))["result"] for s in (1, 2, 3)]
e1 = sum(r["energy"]["total"] for r in one) / 3
e2 = sum(r["energy"]["total"] for r in two) / 3
swap = sum(r["run"]["swap_acceptance"][0] for r in two) / 3
print(f"| {budget} s | {e1:.3f} | {e2:.3f} | {e2 / e1:.4f} | {swap:.2f} |")
PY
done
