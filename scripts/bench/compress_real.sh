#!/usr/bin/env bash
# Rate–distortion of `parsimony dpp compress --bytes N` on real images, side
# by side with JPEG, WebP, AVIF and JPEG 2000 at their best quality within
# the same bytes (../shared/tools/eval/compress_peers.py does that search;
# SSIM and PSNR by ../shared/tools/eval/eval_raster.py for every codec, DPP
# included). Classes: the Noto emoji flattened on white (`parsimony check`
# composites alpha on white), Kodak kodim01-12, the USC-SIPI images.
# Prints a markdown table of means per class, budget and codec, and keeps
# every row in OUT/rows.tsv. Needs ../shared (not part of the repository).
#   scripts/bench/compress_real.sh [OUT_DIR] [BUDGETS] [CLASSES]
#   e.g. scripts/bench/compress_real.sh out/bench/real "500 1024 2048 4096 8192 16384" "emoji kodak usc"
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench/compress_real}
BUDGETS=${2:-"500 1024 2048 4096 8192 16384"}
CLASSES=${3:-"emoji kodak usc"}
SHARED=../shared
[ -d "$SHARED/data" ] || { echo "compress_real.sh: needs ../shared/data" >&2; exit 2; }
scripts/setup.sh >/dev/null
for tool in cjpeg cwebp avifenc opj_compress; do
  command -v $tool >/dev/null || { apt-get install -y -qq --no-install-recommends \
    libjpeg-turbo-progs webp libavif-bin libopenjp2-tools python3-numpy python3-skimage \
    >/dev/null; break; }
done
PY=/usr/bin/python3
mkdir -p "$OUT/img"
# A copy, so that a rebuild while this runs (an hour) cannot break it.
cp build/scheduler/parsimony "$OUT/parsimony"
BIN=$OUT/parsimony
ROWS=$OUT/rows.tsv
: > "$ROWS"
for class in $CLASSES; do
  case $class in
    emoji) inputs=$(ls $SHARED/data/clipart/noto_emoji/png512/*.png) ;;
    kodak) inputs=$(ls $SHARED/data/compress/kodak/kodim*.png) ;;
    kodak6) inputs=$(ls $SHARED/data/compress/kodak/kodim0[1-6].png) ;;
    usc) inputs=$(ls $SHARED/data/compress/usc_sipi/*.png) ;;
    *) echo "unknown class $class" >&2; exit 2 ;;
  esac
  for src in $inputs; do
    name=$(basename "$src" .png)
    img=$OUT/img/$name.png
    $BIN check "$src" -o "$img" --color bgr --quiet
    # The peers' search is deterministic: a rerun into the same OUT (after a
    # change to DPP only) reuses it; delete OUT/*.peers.json to redo it.
    if [ ! -s "$OUT/$name.peers.json" ] || [ "$(cat "$OUT/$name.budgets" 2>/dev/null)" != "$BUDGETS" ]; then
      $PY $SHARED/tools/eval/compress_peers.py "$img" --bytes $BUDGETS --json > "$OUT/$name.peers.json.tmp"
      mv "$OUT/$name.peers.json.tmp" "$OUT/$name.peers.json"
      echo "$BUDGETS" > "$OUT/$name.budgets"
    fi
    $PY - "$OUT/$name.peers.json" "$class" "$name" >> "$ROWS" <<'PYEOF'
import json, sys
d = json.load(open(sys.argv[1]))
for r in d['results']:
    if r.get('feasible'):
        print('\t'.join(map(str, [sys.argv[2], sys.argv[3], r['codec'], r['budget'] if 'budget' in r else r['N'],
                                   r['bytes'], r['ssim'], r['psnr'], 0])))
PYEOF
    for n in $BUDGETS; do
      start=$(date +%s.%N)
      $BIN dpp compress "$img" -o "$OUT/$name.dpp" --bytes "$n" --threads 1 --quiet 2>/dev/null
      end=$(date +%s.%N)
      $BIN dpp decompress "$OUT/$name.dpp" -o "$OUT/$name.dpp.png" --quiet
      $PY $SHARED/tools/eval/eval_raster.py "$img" "$OUT/$name.dpp.png" --json |
        $PY -c "import json,sys; m=json.load(sys.stdin); print('\t'.join(map(str, ['$class', '$name', 'dpp', $n, $(stat -c %s "$OUT/$name.dpp"), m['ssim'], m['psnr'], $end - $start])))" >> "$ROWS"
    done
  done
done
$PY - "$ROWS" <<'PYEOF'
# Means per class and budget. A codec that cannot reach a budget on an image
# (its smallest file is larger) is left out there, and DPP is averaged over
# the same images beside it, so that each row compares like with like.
import sys, collections
rows = [l.rstrip('\n').split('\t') for l in open(sys.argv[1]) if l.strip()]
res = collections.defaultdict(dict)   # (class, budget) -> codec -> image -> (bytes, ssim, psnr, s)
for c, name, codec, n, b, ssim, psnr, sec in rows:
    res[(c, int(n))].setdefault(codec, {})[name] = (int(b), float(ssim), float(psnr), float(sec))
mean = lambda xs: sum(xs) / len(xs) if xs else float('nan')
print('| class | budget (B) | DPP: images, bytes, SSIM, PSNR, s/image | codec | images | codec SSIM / DPP SSIM on them | codec PSNR / DPP PSNR |')
print('| --- | --- | --- | --- | --- | --- | --- |')
for (c, n) in sorted(res):
    d = res[(c, n)].get('dpp', {})
    dpp = '%d, %.0f, %.4f, %.2f, %.1f' % (len(d), mean([v[0] for v in d.values()]), mean([v[1] for v in d.values()]),
                                        mean([v[2] for v in d.values()]), mean([v[3] for v in d.values()]))
    for codec in ['webp', 'avif', 'jpeg', 'jp2']:
        p = res[(c, n)].get(codec, {})
        same = [k for k in p if k in d]
        if not same:
            print('| %s | %d | %s | %s | 0 | – | – |' % (c, n, dpp, codec))
            continue
        print('| %s | %d | %s | %s | %d | %.4f / %.4f | %.2f / %.2f |' % (
            c, n, dpp, codec, len(same), mean([p[k][1] for k in same]), mean([d[k][1] for k in same]),
            mean([p[k][2] for k in same]), mean([d[k][2] for k in same])))
        dpp = '″'
PYEOF
