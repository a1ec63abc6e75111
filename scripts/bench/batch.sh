#!/usr/bin/env bash
# Throughput of `parsimony batch` on many small images: images per second at
# -j 1 (one image at a time, every thread to its replicas) and -j 2 (two
# images at once), against two independent processes each given half the
# inputs (what a user does with GNU parallel or `&`), on generated 512x512
# drawings: 200 through `batch sketch`, 40 through `batch dpp compress`.
# Also checks that -j 1 and -j 2 write the same files. Results:
# docs/BENCHMARKS.md.
#   scripts/bench/batch.sh [OUT_DIR] [SKETCH_COUNT] [COMPRESS_COUNT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/batch}
NS=${2:-200}
NC=${3:-40}
scripts/setup.sh >/dev/null
# A copy: a rebuild during the benchmark must not change the binary.
BIN="$OUT/parsimony"
mkdir -p "$OUT"
cp build/scheduler/parsimony "$BIN"
MAKE=build/tests/parsimony_make_drawing

rm -rf "$OUT/in"
mkdir -p "$OUT/in/sketch" "$OUT/in/compress"
for i in $(seq 1 "$NS"); do
  # Vary what the drawings hold so that jobs take unequal times.
  $MAKE "$OUT/in/sketch/d$i.png" --size 512 --curves $((6 + i % 10)) \
    --thickness $((1 + i % 4)) --seed "$i" > /dev/null
done
for i in $(seq 1 "$NC"); do
  $MAKE "$OUT/in/compress/c$i.png" --size 512 --curves $((8 + i % 12)) \
    --thickness $((2 + i % 5)) --seed $((1000 + i)) > /dev/null
done

now() { date +%s.%N; }
# name command... ; prints seconds
timed() {
  local t0 t1
  t0=$(now)
  "$@"
  t1=$(now)
  echo "$t1 - $t0" | bc -l
}

row() {  # label n seconds base_seconds
  printf '| %s | %d | %.1f | %.2f | %.2f |\n' "$1" "$2" "$3" "$(echo "$2 / $3" | bc -l)" \
    "$(echo "$4 / $3" | bc -l)"
}

bench() {  # command-words... -- count
  local name=$1 count=$2
  shift 2
  local in="$OUT/in/$name"
  rm -rf "$OUT/$name.j1" "$OUT/$name.j2" "$OUT/$name.half"*
  local t1 t2 th
  t1=$(timed "$BIN" batch "$@" "$in" -o "$OUT/$name.j1" -j 1 --quiet)
  t2=$(timed "$BIN" batch "$@" "$in" -o "$OUT/$name.j2" -j 2 --quiet)
  # Two processes, each the default batch (all threads), each half.
  local a=() b=() k=0
  for f in "$in"/*.png; do
    if [ $((k % 2)) -eq 0 ]; then a+=("$f"); else b+=("$f"); fi
    k=$((k + 1))
  done
  local t0
  t0=$(now)
  "$BIN" batch "$@" "${a[@]}" -o "$OUT/$name.half1" -j 1 --quiet &
  local p1=$!
  "$BIN" batch "$@" "${b[@]}" -o "$OUT/$name.half2" -j 1 --quiet &
  local p2=$!
  wait $p1 $p2
  th=$(echo "$(now) - $t0" | bc -l)
  local same=yes
  for f in "$OUT/$name.j1"/*.svg "$OUT/$name.j1"/*.dpp; do
    [ -e "$f" ] || continue
    cmp -s "$f" "$OUT/$name.j2/$(basename "$f")" || same=no
  done
  echo
  echo "batch $* on $count generated 512x512 images (outputs -j 1 = -j 2: $same)"
  echo
  echo "| run | images | seconds | images/s | speed-up vs -j 1 |"
  echo "|---|---|---|---|---|"
  row "-j 1" "$count" "$t1" "$t1"
  row "-j 2" "$count" "$t2" "$t1"
  row "2 processes, half each" "$count" "$th" "$t1"
}

echo "machine: $(nproc) cores, $(date -u +%Y-%m-%d)"
bench sketch "$NS" sketch
bench compress "$NC" dpp compress --bytes 2K
