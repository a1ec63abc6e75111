#!/usr/bin/python3
"""A contact sheet of `parsimony sketch` on every real drawing in a folder, for a person to look
at: each input beside its vectorization (rendered by rsvg-convert), curve ends as red dots, the
curve count under each pair.

  scripts/sketch_contact_sheet.py [--data ../shared/data/sketch] [--bin build/scheduler/parsimony]
                                  [--out docs/images/sketch_contact_sheet.png] [--work out/contact]

The drawings run as one `parsimony batch sketch` (resumable; a rerun reuses what is done).
"""
import argparse
import glob
import os
import re
import subprocess
import sys

import cv2
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..'))
THUMB = 132  # longest side of each picture on the sheet


def curve_ends(svg_text):
    """First and last point of every path's d attribute (M x y ... x y)."""
    ends = []
    for d in re.findall(r' d="([^"]+)"', svg_text):
        numbers = [float(v) for v in re.findall(r'-?\d+(?:\.\d+)?(?:e-?\d+)?', d)]
        if len(numbers) >= 4:
            closed = d.rstrip().endswith(('Z', 'z'))
            if not closed:
                ends.append((numbers[0], numbers[1]))
                ends.append((numbers[-2], numbers[-1]))
    return ends


def thumb(image, scale):
    return cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--data', default=os.path.join(ROOT, '..', 'shared', 'data', 'sketch'))
    ap.add_argument('--bin', default=os.path.join(ROOT, 'build', 'scheduler', 'parsimony'))
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'images', 'sketch_contact_sheet.png'))
    ap.add_argument('--work', default=os.path.join(ROOT, 'out', 'contact'))
    ap.add_argument('--columns', type=int, default=4)
    args = ap.parse_args()

    rc = subprocess.call([args.bin, 'batch', 'sketch', args.data, '-o', args.work, '--quiet'])
    if rc not in (0, 1):
        sys.exit(f'sketch_contact_sheet: the batch failed (exit {rc})')
    cells = []
    for svg in sorted(glob.glob(os.path.join(args.work, '**', '*.svg'), recursive=True)):
        rel = os.path.relpath(svg, args.work)[:-4]
        candidates = [p for p in glob.glob(os.path.join(args.data, rel + '.*'))
                      if not p.endswith('.svg')]
        if not candidates:
            continue
        src = cv2.imread(candidates[0], cv2.IMREAD_COLOR)
        if src is None:
            continue
        h, w = src.shape[:2]
        png = svg[:-4] + '.render.png'
        subprocess.check_call(['rsvg-convert', '-w', str(w), '-h', str(h), '-b', 'white',
                               '-o', png, svg])
        out = cv2.imread(png, cv2.IMREAD_COLOR)
        text = open(svg).read()
        scale = THUMB / max(w, h)
        a, b = thumb(src, scale), thumb(out, scale)
        for x, y in curve_ends(text):
            cv2.circle(b, (int(round(x * scale)), int(round(y * scale))), 2, (0, 0, 255), -1,
                       cv2.LINE_AA)
        pair = np.full((THUMB + 18, 2 * THUMB + 8, 3), 255, np.uint8)
        pair[:a.shape[0], :a.shape[1]] = a
        pair[:b.shape[0], THUMB + 8:THUMB + 8 + b.shape[1]] = b
        label = f'{os.path.basename(rel)}: {text.count("<path")} curves'
        cv2.putText(pair, label, (2, THUMB + 13), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (40, 40, 40), 1,
                    cv2.LINE_AA)
        cells.append(pair)
    if not cells:
        sys.exit('sketch_contact_sheet: no drawing was vectorized')
    rows = []
    for i in range(0, len(cells), args.columns):
        row = cells[i:i + args.columns]
        while len(row) < args.columns:
            row.append(np.full_like(cells[0], 255))
        rows.append(np.hstack([np.pad(c, ((6, 6), (6, 6), (0, 0)), constant_values=255)
                               for c in row]))
    sheet = np.vstack(rows)
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    # 16 colours (black, greys, white, the red dots) keep the sheet small
    # enough to live in the repository.
    try:
        from PIL import Image
        Image.fromarray(sheet[:, :, ::-1]).quantize(colors=16).save(args.out, optimize=True)
    except ImportError:
        cv2.imwrite(args.out, sheet, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f'sketch_contact_sheet: {len(cells)} drawings -> {args.out}')


if __name__ == '__main__':
    main()
