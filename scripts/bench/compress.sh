#!/usr/bin/env bash
# Rate-distortion benchmark of `parsimony dpp compress` against JPEG (cjpeg),
# WebP (cwebp), AVIF (avifenc) and JPEG 2000 (opj_compress): for each image
# and byte budget, each codec's best quality whose file fits the budget, then
# SSIM and PSNR of the decoded image. Results: docs/BENCHMARKS.md.
#   scripts/bench/compress.sh [OUT_DIR] [BUDGETS_KB] [IMAGES]
#   e.g. scripts/bench/compress.sh out/bench/compress "2 4 8 16" "clipart studio photo"
# "photo" uses ../shared/data/compress/kodak/kodim01.png when it is there (not part
# of the repository); generated images otherwise.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/compress}
BUDGETS=${2:-"2 4 8 16"}
IMAGES=${3:-"clipart studio photo"}
mkdir -p "$OUT"
scripts/setup.sh >/dev/null
for tool in cjpeg cwebp avifenc opj_compress; do
  command -v $tool >/dev/null || { apt-get install -y -qq --no-install-recommends \
    libjpeg-turbo-progs webp libavif-bin libopenjp2-tools >/dev/null; break; }
done
BIN=build/scheduler/parsimony
TOOL=build/tests/parsimony_image_tool
size() { stat -c %s "$1"; }

# best_under BUDGET LO HI ENCODE: the largest quality q in [LO, HI] (higher
# q = larger file) whose output fits BUDGET bytes; ENCODE q writes $OUT/cur.
best_under() {
  local budget=$1 lo=$2 hi=$3 enc=$4 best=""
  while [ "$lo" -le "$hi" ]; do
    local mid=$(( (lo + hi) / 2 ))
    $enc "$mid"
    if [ "$(size "$OUT/cur")" -le "$budget" ]; then best=$mid; lo=$((mid + 1)); else hi=$((mid - 1)); fi
  done
  [ -n "$best" ] && $enc "$best" && return 0
  return 1
}

echo "| image | budget | codec | bytes | SSIM | PSNR (dB) |"
echo "| --- | --- | --- | --- | --- | --- |"
for name in $IMAGES; do
  in="$OUT/$name.png"
  case $name in
    photo)
      if [ -f ../shared/data/compress/kodak/kodim01.png ]; then
        $TOOL convert ../shared/data/compress/kodak/kodim01.png "$in"
      else
        $TOOL make studio "$in" --seed 7
      fi ;;
    *) $TOOL make "$name" "$in" ;;
  esac
  $TOOL convert "$in" "$OUT/$name.ppm"
  raw=$(size "$OUT/$name.ppm")
  for kb in $BUDGETS; do
    budget=$((kb * 1024))
    report() {  # codec decoded.png
      local bytes=$(size "$OUT/cur")
      read -r ssim psnr < <($TOOL compare "$in" "$2")
      echo "| $name | $kb KB | $1 | $bytes | $ssim | $psnr |"
    }
    enc_jpeg() { cjpeg -quality "$1" -optimize -outfile "$OUT/cur" "$OUT/$name.ppm" 2>/dev/null; }
    if best_under $budget 1 100 enc_jpeg; then
      djpeg -outfile "$OUT/dec.ppm" "$OUT/cur" && $TOOL convert "$OUT/dec.ppm" "$OUT/dec.png" && report JPEG "$OUT/dec.png"
    else echo "| $name | $kb KB | JPEG | - | - | - |"; fi
    enc_webp() { cwebp -quiet -q "$1" -m 6 "$in" -o "$OUT/cur"; }
    if best_under $budget 0 100 enc_webp; then
      dwebp -quiet "$OUT/cur" -o "$OUT/dec.png" && report WebP "$OUT/dec.png"
    else echo "| $name | $kb KB | WebP | - | - | - |"; fi
    enc_avif() { avifenc -s 6 --min $((63 - $1)) --max $((63 - $1)) "$in" "$OUT/cur.avif" >/dev/null && mv "$OUT/cur.avif" "$OUT/cur"; }
    if best_under $budget 0 63 enc_avif; then
      cp "$OUT/cur" "$OUT/dec.avif" && avifdec "$OUT/dec.avif" "$OUT/dec.png" >/dev/null && report AVIF "$OUT/dec.png"
    else echo "| $name | $kb KB | AVIF | - | - | - |"; fi
    # JPEG 2000 by compression ratio: q -> ratio raw / (q / 400 of the budget).
    enc_j2k() { local ratio=$(python3 -c "print(max(1.0, $raw / ($budget * $1 / 400)))")
                opj_compress -i "$OUT/$name.ppm" -o "$OUT/cur.j2k" -r "$ratio" >/dev/null 2>&1 && mv "$OUT/cur.j2k" "$OUT/cur"; }
    if best_under $budget 1 400 enc_j2k; then
      cp "$OUT/cur" "$OUT/dec.j2k" && opj_decompress -i "$OUT/dec.j2k" -o "$OUT/dec.ppm" >/dev/null 2>&1 &&
        $TOOL convert "$OUT/dec.ppm" "$OUT/dec.png" && report "JPEG 2000" "$OUT/dec.png"
    else echo "| $name | $kb KB | JPEG 2000 | - | - | - |"; fi
    # DPP: a point cap from the budget (about 3.5 bytes a point), one
    # correction from the measured size.
    points=$((budget * 10 / 35))
    for pass in 1 2 3; do
      proposals=$(( points * 200 > 200000 ? points * 200 : 200000 ))
      $BIN dpp compress "$in" -o "$OUT/cur" --points "$points" --proposals "$proposals" --quiet
      got=$(size "$OUT/cur")
      if [ "$got" -le "$budget" ] && { [ "$pass" -ge 2 ] || [ $((got * 10)) -ge $((budget * 9)) ]; }; then
        break
      fi
      points=$(python3 -c "print(int($points * $budget / $got * 0.97))")
    done
    $BIN dpp decompress "$OUT/cur" -o "$OUT/dec.png" --quiet && report "DPP (parsimony)" "$OUT/dec.png"
  done
done
