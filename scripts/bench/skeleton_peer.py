#!/usr/bin/python3
"""The do-it-yourself line extractor a user would otherwise reach for:
Otsu threshold, then scikit-image's skeletonize, chained into polylines
between end and junction pixels, written as an SVG of pixel-centre
polylines (one path). Used by scripts/bench/lines_real.sh beside
`parsimony dpp lines`.

  skeleton_peer.py IN.png OUT.svg    prints {"polylines": N, "seconds": S}
"""
import json
import sys
import time

import cv2
import numpy as np
from skimage.morphology import skeletonize


def main():
    src, dst = sys.argv[1:3]
    start = time.time()
    gray = cv2.imread(src, cv2.IMREAD_GRAYSCALE)
    if gray is None:
        sys.exit(f"skeleton_peer.py: cannot read {src}")
    # Lines are the minority class: dark on white paper, light on a dark
    # background.
    _, ink = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    ink = ink > 0
    if ink.mean() > 0.5:
        ink = ~ink
    skel = skeletonize(ink)
    h, w = skel.shape
    ys, xs = np.nonzero(skel)
    index = -np.ones((h, w), np.int64)
    index[ys, xs] = np.arange(len(xs))
    offsets = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
    neighbours = [[] for _ in range(len(xs))]
    for dy, dx in offsets:
        ny, nx = ys + dy, xs + dx
        ok = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
        idx = np.nonzero(ok)[0]
        other = index[ny[idx], nx[idx]]
        for a, b in zip(idx[other >= 0], other[other >= 0]):
            neighbours[a].append(int(b))
    used = set()
    lines = []

    def walk(a, b):
        line = [a]
        prev, cur = a, b
        used.add((min(a, b), max(a, b)))
        while True:
            line.append(cur)
            n = neighbours[cur]
            if len(n) != 2:
                break
            nxt = n[0] if n[1] == prev else n[1]
            key = (min(cur, nxt), max(cur, nxt))
            if key in used:
                break
            used.add(key)
            prev, cur = cur, nxt
        lines.append(line)

    for a in range(len(xs)):
        if len(neighbours[a]) != 2:
            for b in neighbours[a]:
                if (min(a, b), max(a, b)) not in used:
                    walk(a, b)
    for a in range(len(xs)):  # loops of degree-2 pixels
        for b in neighbours[a]:
            if (min(a, b), max(a, b)) not in used:
                walk(a, b)
    parts = []
    for line in lines:
        coords = [f"{xs[i] + 0.5:g} {ys[i] + 0.5:g}" for i in line]
        parts.append("M " + coords[0] + " L " + " ".join(coords[1:]))
    with open(dst, "w") as f:
        f.write(f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
                f'viewBox="0 0 {w} {h}"><path id="skeleton" fill="none" stroke="#d91a1a" '
                f'stroke-width="1.5" d="{" ".join(parts)}"/></svg>\n')
    print(json.dumps({"polylines": len(lines), "seconds": time.time() - start}))


if __name__ == "__main__":
    main()
