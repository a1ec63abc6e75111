#!/usr/bin/env bash
# `parsimony clipart` on real images beside VTracer (`poster` preset,
# ../shared/tools/peers/vtracer.js) and potrace (../shared/tools/peers/potrace.sh,
# black and white): SSIM of the render (rsvg-convert over white) against the
# input, paths, gzip bytes of the SVG, gradients used, seconds; and, from the
# emoji's own SVGs, how many gradients and paths the artist used. Inputs:
# the Noto emoji of ../shared/data/clipart/noto_emoji/png512 flattened on
# white (`parsimony check` composites alpha on white), and Kodak photos
# (default kodim01-04) with the photograph settings --lambda 0.5
# --mean-shift. Prints one markdown row per image and tool, then the means
# per class; rows also in OUT/rows.tsv. Needs ../shared (not part of the
# repository) and node for VTracer.
#   scripts/bench/clipart.sh [OUT_DIR] [KODAK_NUMBERS]
#   e.g. scripts/bench/clipart.sh out/bench/clipart "01 02 03 04"
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/clipart}
KODAK=${2:-"01 02 03 04"}
SHARED=../shared
[ -d "$SHARED/data/clipart/noto_emoji" ] || { echo "clipart.sh: needs ../shared/data" >&2; exit 2; }
scripts/setup.sh >/dev/null
command -v potrace >/dev/null && command -v convert >/dev/null && command -v bc >/dev/null ||
  apt-get install -y -qq --no-install-recommends potrace imagemagick bc >/dev/null
[ -d "$SHARED/tools/node/node_modules/@neplex" ] ||
  (cd "$SHARED/tools/node" && npm install --no-audit --no-fund >/dev/null)
mkdir -p "$OUT/img"
# A copy, so that a rebuild while this runs cannot break it.
cp build/scheduler/parsimony "$OUT/parsimony"
BIN=$OUT/parsimony
TOOL=build/tests/parsimony_image_tool
ROWS=$OUT/rows.tsv
: > "$ROWS"
now() { date +%s.%N; }
count() { (grep -o "$1" "$2" || true) | wc -l; }  # occurrences of a pattern

measure() {  # class name tool svg seconds flat
  local class=$1 name=$2 tool=$3 svg=$4 secs=$5 flat=$6 ssim paths gz grads w h
  read -r w h < <(identify -format '%w %h\n' "$flat")
  rsvg-convert -b white -w "$w" -h "$h" -o "$svg.png" "$svg"
  ssim=$($TOOL compare "$flat" "$svg.png" | cut -d' ' -f1)
  paths=$(count '<path' "$svg")
  gz=$(gzip -9 -c "$svg" | wc -c)
  grads=$(count '<linearGradient\|<radialGradient' "$svg")
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%.2f\t%s\n' "$name" "$tool" "$ssim" "$paths" "$gz" "$grads" \
    "$secs" "$class" >> "$ROWS"
  printf '| %s | %s | %s | %s | %s | %s | %.2f |\n' "$name" "$tool" "$ssim" "$paths" "$gz" \
    "$grads" "$secs"
}

run_all() {  # class name flat [parsimony options...]
  local class=$1 name=$2 flat=$3 t
  shift 3
  t=$(now)
  $BIN clipart "$flat" -o "$OUT/img/$name.parsimony.svg" --report "$OUT/img/$name.json" \
    --threads 1 --quiet "$@"
  measure "$class" "$name" parsimony "$OUT/img/$name.parsimony.svg" "$(echo "$(now) - $t" | bc)" "$flat"
  t=$(now)
  node "$SHARED/tools/peers/vtracer.js" "$flat" "$OUT/img/$name.vtracer.svg" --preset poster 2>/dev/null
  measure "$class" "$name" vtracer "$OUT/img/$name.vtracer.svg" "$(echo "$(now) - $t" | bc)" "$flat"
  t=$(now)
  "$SHARED/tools/peers/potrace.sh" "$flat" "$OUT/img/$name.potrace.svg" >/dev/null 2>&1
  measure "$class" "$name" potrace "$OUT/img/$name.potrace.svg" "$(echo "$(now) - $t" | bc)" "$flat"
}

echo "| image | tool | SSIM | paths | gzip bytes | gradients | seconds |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
for png in "$SHARED"/data/clipart/noto_emoji/png512/*.png; do
  name=$(basename "$png" .png)
  flat=$OUT/img/$name.png
  $BIN check "$png" -o "$flat" --color bgr --quiet
  run_all emoji "$name" "$flat"
  src=$SHARED/data/clipart/noto_emoji/svg/$name.svg
  if [ -f "$src" ]; then
    printf '%s\tartist\t-\t%s\t%s\t%s\t-\temoji\n' "$name" "$(count '<path' "$src")" \
      "$(gzip -9 -c "$src" | wc -c)" "$(count '<linearGradient\|<radialGradient' "$src")" >> "$ROWS"
  fi
done
for k in $KODAK; do
  name=kodim$k
  flat=$OUT/img/$name.png
  $BIN check "$SHARED/data/compress/kodak/$name.png" -o "$flat" --color bgr --quiet
  run_all kodak "$name" "$flat" --lambda 0.5 --mean-shift
done

echo
echo "| class | tool | images | mean SSIM | paths (total) | gzip bytes (total) | gradients (total) | mean seconds |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for class in emoji kodak; do
  for tool in parsimony vtracer potrace artist; do
    awk -F'\t' -v t=$tool -v c=$class '$2 == t && $8 == c {
        n++; if ($3 != "-") s += $3; p += $4; g += $5; gr += $6; if ($7 != "-") sec += $7 }
      END { if (n) printf "| %s | %s | %d | %s | %d | %d | %d | %s |\n", c, t, n,
        (t == "artist" ? "-" : sprintf("%.4f", s / n)), p, g, gr,
        (t == "artist" ? "-" : sprintf("%.2f", sec / n)) }' "$ROWS"
  done
done
