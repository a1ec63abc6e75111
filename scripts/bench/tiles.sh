#!/usr/bin/env bash
# Tiled `dpp compress` on large images: wall time and peak RSS at 1 and 2
# threads (/usr/bin/time -v), whether the files are identical, SSIM, and the
# SSIM of 16 px bands across tile borders against bands through the tiles'
# middles (`parsimony_image_tool seams`); and on a 2 MP image, tiled against
# untiled at the same budget. Results: docs/BENCHMARKS.md.
#   scripts/bench/tiles.sh [OUT_DIR]
# The 12.5 MP leaf photo is used when ../shared/data is there.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/tiles}
mkdir -p "$OUT"
scripts/setup.sh >/dev/null
BIN=build/scheduler/parsimony
TOOL=build/tests/parsimony_image_tool
peak() { grep "Maximum resident" "$1" | awk '{print $6}'; }
wall() { grep "Elapsed (wall" "$1" | awk '{print $8}'; }

run_large() {  # name image budget
  local name=$1 img=$2 budget=$3
  for th in 1 2; do
    /usr/bin/time -v $BIN dpp compress "$img" -o "$OUT/$name.$th.dpp" --bytes "$budget" \
      --threads $th --quiet 2> "$OUT/$name.$th.time" || { cat "$OUT/$name.$th.time"; exit 1; }
  done
  cmp -s "$OUT/$name.1.dpp" "$OUT/$name.2.dpp" && same=yes || same=no
  $BIN check "$img" -o "$OUT/$name.png" --color bgr --quiet
  $BIN dpp decompress "$OUT/$name.2.dpp" -o "$OUT/$name.dec.png" --quiet
  read -r ssim psnr < <($TOOL compare "$OUT/$name.png" "$OUT/$name.dec.png")
  read -r seam inner < <($TOOL seams "$OUT/$name.png" "$OUT/$name.dec.png" 1024)
  echo "| $name | $budget | $(stat -c %s "$OUT/$name.2.dpp") | $(wall "$OUT/$name.1.time") | $(wall "$OUT/$name.2.time") | $(peak "$OUT/$name.2.time") KB | $same | $ssim | $seam / $inner |"
}

echo "| image | --bytes | bytes | 1 thread (m:s) | 2 threads (m:s) | peak RSS (2 threads) | 1 = 2 threads | SSIM | seam / inner bands SSIM |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
$TOOL make clipart "$OUT/gen6mp.png" --size 2450 --seed 4
run_large "generated 6 MP" "$OUT/gen6mp.png" 8K
LEAF=../shared/data/linenet/leaf_zelkova/Zelkova_serrata_0.jpg
[ -f "$LEAF" ] && run_large "leaf 11 MP" "$LEAF" 64K

echo
echo "| 2 MP image | --bytes | tiled bytes | tiled SSIM | untiled bytes | untiled SSIM |"
echo "| --- | --- | --- | --- | --- | --- |"
run_2mp() {  # name image
  local name=$1 img=$2
  for kind in tiled untiled; do
    tile=1024; [ $kind = untiled ] && tile=2000
    $BIN dpp compress "$img" -o "$OUT/2mp.$kind.dpp" --bytes 12K --tile $tile --quiet 2>/dev/null
    $BIN dpp decompress "$OUT/2mp.$kind.dpp" -o "$OUT/2mp.$kind.png" --quiet
  done
  echo "| $name | 12K | $(stat -c %s "$OUT/2mp.tiled.dpp") | $($TOOL compare "$img" "$OUT/2mp.tiled.png" | cut -d' ' -f1) | $(stat -c %s "$OUT/2mp.untiled.dpp") | $($TOOL compare "$img" "$OUT/2mp.untiled.png" | cut -d' ' -f1) |"
}
$TOOL make studio "$OUT/gen2mp.png" --size 1448 --seed 3
run_2mp "generated studio 1448²" "$OUT/gen2mp.png"
if [ -f "$LEAF" ]; then
  $TOOL crop "$LEAF" "$OUT/leaf2mp.png" 1448
  run_2mp "leaf photo, 1448² at its centre" "$OUT/leaf2mp.png"
fi
