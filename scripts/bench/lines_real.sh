#!/usr/bin/env bash
# `parsimony dpp lines` on images no test made: thin curved drawings of
# ../shared/tools/gen/gen_lines.py (line_t1, line_t2 at 768x768; precision,
# recall and F at 2 px by ../shared/tools/eval/eval_sketch.py; one thread)
# and the 12.5 MP Zelkova leaf vein image of ../shared/data/linenet (tiled,
# two threads; precision and recall at 3 px against its skeleton image, a
# network's output, so approximate). Needs ../shared (not part of the
# project) and python3 with numpy, scipy and OpenCV. Results:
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

echo "| drawing | seconds (1 thread) | polylines | precision 2 px | recall 2 px | F 2 px |"
echo "| --- | --- | --- | --- | --- | --- |"
for seed in $SEEDS; do
  g="$OUT/gen-$seed"
  [ -f "$g/gt.json" ] || $PY $SHARED/tools/gen/gen_lines.py --seed "$seed" --out "$g" --size 768 > /dev/null
  for t in 1 2; do
    start=$(date +%s.%N)
    $BIN dpp lines "$g/line_t$t.png" -o "$g/t$t.svg" --threads 1 --quiet --report "$g/t$t.json"
    end=$(date +%s.%N)
    $PY $SHARED/tools/eval/eval_sketch.py "$g/t$t.svg" "$g/gt.json" --json > "$g/t$t.eval.json"
    $PY - "seed $seed line_t$t" "$(seconds "$start" "$end")" "$g/t$t.json" "$g/t$t.eval.json" <<'PY'
import json, sys
name, secs, report, ev = sys.argv[1:]
r = json.load(open(report))["result"]
e = json.load(open(ev))
print(f"| {name} | {secs} | {r['polylines']} | {e['precision_2px']:.3f} | {e['recall_2px']:.3f} | {e['f_2px']:.3f} |")
PY
  done
done

LEAF=$SHARED/data/linenet/leaf_zelkova
if [ -f "$LEAF/vein_Zelkova_serrata_0.png" ]; then
  echo
  echo "| leaf | size | tiles | seconds (2 threads) | peak RSS MB | polylines | precision 3 px | recall 3 px |"
  echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
  start=$(date +%s.%N)
  /usr/bin/time -f "%M" -o "$OUT/leaf.rss" \
    $BIN dpp lines "$LEAF/vein_Zelkova_serrata_0.png" -o "$OUT/leaf.svg" --threads 2 --quiet \
    --report "$OUT/leaf.json"
  end=$(date +%s.%N)
  $PY - "$(seconds "$start" "$end")" "$OUT/leaf.rss" "$OUT/leaf.json" "$OUT/leaf.svg" \
    "$LEAF/skeleton_Zelkova_serrata_0.png" "$OUT/leaf_overlay.png" <<'PY'
import json, re, sys
import cv2
import numpy as np
secs, rss, report, svg, skel_path, overlay_path = sys.argv[1:]
r = json.load(open(report))["result"]
skel = cv2.imread(skel_path, cv2.IMREAD_GRAYSCALE) > 127
h, w = skel.shape
# Our polylines, from the SVG's M/L/Z path data.
ours = np.zeros((h, w), np.uint8)
samples = []
for d in re.findall(r' d="([^"]*)"', open(svg).read()):
    for sub in re.findall(r'M[^M]*', d):
        nums = [float(v) for v in re.findall(r'-?[\d.]+(?:e-?\d+)?', sub)]
        pts = np.array(nums).reshape(-1, 2)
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
print(f"| zelkova | {w}x{h} | {r.get('tiles', 1)} | {secs} | {peak:.0f} | {r['polylines']} | {precision:.3f} | {recall:.3f} |")
small = cv2.resize(cv2.cvtColor((~skel).astype(np.uint8) * 255, cv2.COLOR_GRAY2BGR), (w // 4, h // 4),
                   interpolation=cv2.INTER_AREA)
small[cv2.resize(ours, (w // 4, h // 4), interpolation=cv2.INTER_AREA) > 40] = (0, 0, 220)
cv2.imwrite(overlay_path, small)
PY
fi
