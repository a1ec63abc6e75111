#!/usr/bin/env bash
# `parsimony dpp lines` on images no test made: thin curved drawings of
# ../shared/tools/gen/gen_lines.py (line_t1, line_t2, sketchy_noisy at
# 768x768; precision,
# recall and F at 2 px by ../shared/tools/eval/eval_sketch.py; one thread)
# and the 12.5 MP Zelkova leaf vein image of ../shared/data/linenet (tiled,
# two threads; precision and recall at 3 px against its skeleton image, a
# network's output, so approximate), each beside what a user would
# otherwise do (Otsu threshold + scikit-image skeletonize, chained into
# polylines: scripts/bench/skeleton_peer.py). Needs ../shared (not part of
# the project) and python3 with numpy, scipy, scikit-image and OpenCV
# (Debian: python3-opencv python3-scipy python3-skimage). Results:
# docs/BENCHMARKS.md.
#   scripts/bench/lines_real.sh [OUT_DIR] [SEEDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/lines_real}
SEEDS=${2:-"1 2 3"}
BUILD=${BUILD:-build}
BIN=$BUILD/scheduler/parsimony
SHARED=../shared
PY=${PY:-/usr/bin/python3}
[ -x "$BIN" ] || { echo "build first: scripts/test.sh (or BUILD=dir)" >&2; exit 1; }
[ -d "$SHARED/tools/gen" ] || { echo "lines_real.sh: needs ../shared" >&2; exit 2; }
mkdir -p "$OUT"

seconds() { python3 -c "import sys;print('%.1f'%(float(sys.argv[2])-float(sys.argv[1])))" "$1" "$2"; }

PEER=scripts/bench/skeleton_peer.py
echo "| drawing | tool | seconds (1 thread) | polylines | vertices | precision 2 px | recall 2 px | F 2 px | junction recall 3 px |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
row() {  # NAME TOOL SECONDS POLYLINES SVG GT
  $PY $SHARED/tools/eval/eval_sketch.py "$5" "$6" --json > "$5.eval.json"
  $PY - "$1" "$2" "$3" "$4" "$5.eval.json" <<'PY'
import json, sys
name, tool, secs, polylines, ev = sys.argv[1:]
e = json.load(open(ev))
print(f"| {name} | {tool} | {secs} | {polylines} | {e['control_points']} | {e['precision_2px']:.3f} "
      f"| {e['recall_2px']:.3f} | {e['f_2px']:.3f} | {e['junction_recall']:.2f} |")
PY
}
field() { $PY -c "import json,sys;d=json.load(open(sys.argv[1]));print(d.get('result', d)[sys.argv[2]])" "$1" "$2"; }
for seed in $SEEDS; do
  g="$OUT/gen-$seed"
  [ -f "$g/gt.json" ] || $PY $SHARED/tools/gen/gen_lines.py --seed "$seed" --out "$g" --size 768 > /dev/null
  for img in line_t1 line_t2 sketchy_noisy; do
    start=$(date +%s.%N)
    $BIN dpp lines "$g/$img.png" -o "$g/$img.svg" --threads 1 --quiet --report "$g/$img.json"
    end=$(date +%s.%N)
    row "seed $seed $img" "dpp lines" "$(seconds "$start" "$end")" \
      "$(field "$g/$img.json" polylines)" "$g/$img.svg" "$g/gt.json"
    $PY $PEER "$g/$img.png" "$g/$img.skeleton.svg" > "$g/$img.skeleton.json"
    row "seed $seed $img" "Otsu + skeletonize" \
      "$($PY -c "import json,sys;print('%.1f'%json.load(open(sys.argv[1]))['seconds'])" "$g/$img.skeleton.json")" \
      "$(field "$g/$img.skeleton.json" polylines)" "$g/$img.skeleton.svg" "$g/gt.json"
  done
done

LEAF=$SHARED/data/linenet/leaf_zelkova
leaf_row() {  # TOOL SECONDS RSS_FILE TILES POLYLINES SVG OVERLAY
  $PY - "$@" "$LEAF/skeleton_Zelkova_serrata_0.png" <<'PY'
import json, re, sys
import cv2
import numpy as np
tool, secs, rss, tiles, polylines, svg, overlay_path, skel_path = sys.argv[1:]
skel = cv2.imread(skel_path, cv2.IMREAD_GRAYSCALE) > 127
h, w = skel.shape
# Our polylines, from the SVG's M/L/Z path data.
ours = np.zeros((h, w), np.uint8)
samples = []
vertices = 0
for d in re.findall(r' d="([^"]*)"', open(svg).read()):
    for sub in re.findall(r'M[^M]*', d):
        nums = [float(v) for v in re.findall(r'-?[\d.]+(?:e-?\d+)?', sub)]
        pts = np.array(nums).reshape(-1, 2)
        vertices += len(pts)
        if sub.rstrip().endswith('Z'):
            pts = np.vstack([pts, pts[:1]])
        for a, b in zip(pts[:-1], pts[1:]):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / 0.5)))
            for t in np.linspace(0, 1, n + 1):
                samples.append(a + t * (b - a))
        cv2.polylines(ours, [np.round(pts * 4).astype(np.int32)], False, 255, 1, cv2.LINE_8, 2)
samples = np.array(samples) if samples else np.zeros((0, 2))
# Distance to the nearest skeleton pixel centre / nearest of our lines.
d_skel = cv2.distanceTransform((~skel).astype(np.uint8), cv2.DIST_L2, 5)
d_ours = cv2.distanceTransform((ours == 0).astype(np.uint8), cv2.DIST_L2, 5)
if len(samples):
    xs = np.clip(samples[:, 0].astype(int), 0, w - 1)
    ys = np.clip(samples[:, 1].astype(int), 0, h - 1)
    precision = float((d_skel[ys, xs] <= 3).mean())
else:
    precision = 0.0
recall = float((d_ours[skel] <= 3).mean()) if skel.any() else 0.0
peak = int(open(rss).read().strip().splitlines()[-1]) / 1024
print(f"| zelkova {w}x{h} | {tool} | {tiles} | {secs} | {peak:.0f} | {polylines} | {vertices} | {precision:.3f} | {recall:.3f} |")
small = cv2.resize(cv2.cvtColor((~skel).astype(np.uint8) * 255, cv2.COLOR_GRAY2BGR), (w // 4, h // 4),
                   interpolation=cv2.INTER_AREA)
small[cv2.resize(ours, (w // 4, h // 4), interpolation=cv2.INTER_AREA) > 40] = (0, 0, 220)
cv2.imwrite(overlay_path, small)
PY
}
if [ -f "$LEAF/vein_Zelkova_serrata_0.png" ]; then
  echo
  echo "| leaf | tool | tiles | seconds | peak RSS MB | polylines | vertices | precision 3 px | recall 3 px |"
  echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
  # Defaults (for an image in tiles: one polarity, auto, light here, and
  # coarse passes at 1/2 and 1/4 for the midrib, wider than --band 3), then
  # one pass of either polarity, the defaults of an image in one tile.
  for variant in default narrow; do
    flags=""
    [ "$variant" = narrow ] && flags="--polarity either --coarse 0"
    start=$(date +%s.%N)
    /usr/bin/time -f "%M" -o "$OUT/leaf_$variant.rss" \
      $BIN dpp lines "$LEAF/vein_Zelkova_serrata_0.png" -o "$OUT/leaf_$variant.svg" --threads 2 \
      --quiet --report "$OUT/leaf_$variant.json" $flags
    end=$(date +%s.%N)
    leaf_row "dpp lines ${flags:-(defaults)}, 2 threads" "$(seconds "$start" "$end")" \
      "$OUT/leaf_$variant.rss" "$(field "$OUT/leaf_$variant.json" tiles)" \
      "$(field "$OUT/leaf_$variant.json" polylines)" "$OUT/leaf_$variant.svg" \
      "$OUT/leaf_${variant}_overlay.png"
  done
  start=$(date +%s.%N)
  /usr/bin/time -f "%M" -o "$OUT/leaf_skeleton.rss" \
    $PY $PEER "$LEAF/vein_Zelkova_serrata_0.png" "$OUT/leaf_skeleton.svg" > "$OUT/leaf_skeleton.json"
  end=$(date +%s.%N)
  leaf_row "Otsu + skeletonize, 1 thread" "$(seconds "$start" "$end")" "$OUT/leaf_skeleton.rss" 1 \
    "$(field "$OUT/leaf_skeleton.json" polylines)" "$OUT/leaf_skeleton.svg" \
    "$OUT/leaf_skeleton_overlay.png"
fi
