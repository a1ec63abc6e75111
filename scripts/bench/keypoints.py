#!/usr/bin/python3
"""Ends, junctions and corners of a centerline SVG against keypoints.

  keypoints.py OUTPUT.svg KEYPOINTS.pts [--radius-frac 0.01] [--overlay IN.png OUT.png]

KEYPOINTS.pts: a count line, then one keypoint per line, "row col class"
(class 1: free end, 3: junction, 5: sharp corner). The columns are (y, x):
Puhachov et al. 2021's example.pts has a first coordinate up to 319 on a
305-wide, 342-high image, and drawn as (y, x) its points sit on the
drawing's ends, junctions and corners (drawn as (x, y) they do not).

The SVG's paths are open Bézier curves (M then L, Q or C, absolute, as
`parsimony sketch` and `parsimony dpp sketch` write them). Curve ends
closer than the stroke width are one node. A node is
  - a junction when three or more curve ends meet there, or when a single
    end touches another curve's interior (a T);
  - a corner when two ends meet there and the path turns by more than 45
    degrees;
  - a free end when one end is there and it touches no other curve;
and a curve's own sharp turns (a Bézier joint inside a path with more than
one segment) are corners too. Keypoints match one to one, nearest first,
within radius-frac times the image height; precision and recall per class
and over all three. Prints one JSON object.
"""
import argparse
import json
import math
import re
import sys

import numpy as np


def parse_svg(path):
    text = open(path).read()
    m = re.search(r'viewBox="([-0-9. ]+)"', text)
    box = [float(v) for v in m.group(1).split()] if m else None
    width = re.search(r'width="([0-9.]+)"', text)
    stroke = [float(v) for v in re.findall(r'stroke-width="([0-9.]+)"', text)]
    curves = []  # each: list of Bézier segments, each a list of control points
    for d in re.findall(r'<path[^>]* d="([^"]*)"', text):
        tokens = re.findall(r'[MLQCZmlqcz]|-?[0-9.]+(?:e-?[0-9]+)?', d)
        segments, at, cmd, nums = [], None, None, []
        need = {'M': 2, 'L': 2, 'Q': 4, 'C': 6}
        for t in tokens:
            if t.isalpha():
                cmd, nums = t.upper(), []
                if cmd == 'Z' and segments:
                    segments.append([at, segments[0][0]])
                continue
            nums.append(float(t))
            if cmd in need and len(nums) == need[cmd]:
                pts = [np.array(nums[i:i + 2]) for i in range(0, len(nums), 2)]
                if cmd == 'M':
                    at = pts[0]
                    cmd = 'L'  # implicit lineto after moveto
                else:
                    segments.append([at] + pts)
                    at = pts[-1]
                nums = []
        if segments:
            curves.append(segments)
    return curves, (box[3] if box else None), (float(np.median(stroke)) if stroke else 3.0)


def bezier(points, t):
    pts = list(points)
    while len(pts) > 1:
        pts = [(1 - t) * a + t * b for a, b in zip(pts, pts[1:])]
    return pts[0]


def tangent_out(segment, at_start):
    """Unit direction leaving the curve's end into the curve."""
    pts = segment if at_start else segment[::-1]
    for q in pts[1:]:
        v = q - pts[0]
        if np.linalg.norm(v) > 1e-6:
            return v / np.linalg.norm(v)
    return np.array([1.0, 0.0])


def keypoints(curves, stroke):
    samples = []  # (point, curve index, parameter along curve in [0, 1])
    for ci, segs in enumerate(curves):
        for si, seg in enumerate(segs):
            for k in range(21):
                t = k / 20
                samples.append((bezier(seg, t), ci, (si + t) / len(segs)))
    ends = []  # (point, curve, outgoing direction)
    for ci, segs in enumerate(curves):
        ends.append((segs[0][0], ci, tangent_out(segs[0], True)))
        ends.append((segs[-1][-1], ci, tangent_out(segs[-1], False)))
    merge = max(2.0, stroke)
    nodes = []  # lists of end indices
    for i, (p, _, _) in enumerate(ends):
        for n in nodes:
            if np.linalg.norm(ends[n[0]][0] - p) <= merge:
                n.append(i)
                break
        else:
            nodes.append([i])
    out = []
    for n in nodes:
        p = np.mean([ends[i][0] for i in n], axis=0)
        if len(n) >= 3:
            out.append((p, 3))
        elif len(n) == 2:
            a, b = ends[n[0]][2], ends[n[1]][2]
            # Straight through: the two outgoing directions are opposite.
            turn = math.degrees(math.acos(max(-1.0, min(1.0, -float(a @ b)))))
            if turn > 45:
                out.append((p, 5))
        else:
            own = ends[n[0]][1]
            touch = any(c != own and 0.02 < t < 0.98 and np.linalg.norm(q - p) <= stroke
                        for q, c, t in samples)
            out.append((p, 3 if touch else 1))
    for segs in curves:
        for s0, s1 in zip(segs, segs[1:]):
            a, b = tangent_out(s0, False), tangent_out(s1, True)
            turn = math.degrees(math.acos(max(-1.0, min(1.0, -float(a @ b)))))
            if turn > 45:
                out.append((s1[0], 5))
    return out


def match(found, truth, radius):
    pairs = sorted((np.linalg.norm(f - t), i, j) for i, f in enumerate(found)
                   for j, t in enumerate(truth))
    used_f, used_t, hits = set(), set(), 0
    for d, i, j in pairs:
        if d > radius:
            break
        if i in used_f or j in used_t:
            continue
        used_f.add(i)
        used_t.add(j)
        hits += 1
    return hits


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('svg')
    ap.add_argument('pts')
    ap.add_argument('--radius-frac', type=float, default=0.01)
    ap.add_argument('--overlay', nargs=2, metavar=('IN', 'OUT'))
    args = ap.parse_args()
    curves, height, stroke = parse_svg(args.svg)
    rows = np.loadtxt(args.pts, skiprows=1)
    truth = [(np.array([r[1], r[0]]), int(r[2])) for r in rows]
    if height is None:
        sys.exit('keypoints.py: the SVG has no viewBox')
    radius = args.radius_frac * height
    found = keypoints(curves, stroke)
    report = {'svg': args.svg, 'curves': len(curves), 'radius_px': round(radius, 2),
              'stroke_px': stroke}
    names = {1: 'ends', 3: 'junctions', 5: 'corners'}
    for cls, name in list(names.items()) + [(0, 'all')]:
        f = [p for p, c in found if cls in (0, c)]
        t = [p for p, c in truth if cls in (0, c)]
        hits = match(f, t, radius)
        report[name] = {'found': len(f), 'true': len(t), 'matched': hits,
                        'precision': round(hits / len(f), 3) if f else None,
                        'recall': round(hits / len(t), 3) if t else None}
    if args.overlay:
        import cv2
        img = cv2.imread(args.overlay[0], cv2.IMREAD_UNCHANGED)
        if img.ndim == 3 and img.shape[2] == 4:
            a = img[:, :, 3:4] / 255.0
            img = (img[:, :, :3] * a + 255 * (1 - a)).astype(np.uint8)
        colour = {1: (0, 0, 255), 3: (0, 160, 0), 5: (255, 0, 0)}
        for segs in curves:
            for seg in segs:
                pts = np.array([bezier(seg, k / 30) for k in range(31)], np.int32)
                cv2.polylines(img, [pts], False, (160, 160, 160), 1, cv2.LINE_AA)
        for p, c in truth:
            cv2.circle(img, tuple(int(v) for v in p), max(2, int(radius)), colour[c], 1)
        for p, c in found:
            q = tuple(int(v) for v in p)
            cv2.drawMarker(img, q, colour[c], cv2.MARKER_CROSS, 7, 1)
        cv2.imwrite(args.overlay[1], img)
    print(json.dumps(report))


if __name__ == '__main__':
    main()
