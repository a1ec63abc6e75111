#!/usr/bin/env bash
# The main job: vectorizes every drawing in examples/ into out/sketch/ and
# every clipart in examples/clipart/ into out/clipart/ (SVG + JSON report
# each), after checking every image as the models load it (out/check/),
# and writes a page per batch to look at them in a browser
# (out/sketch/index.html, out/clipart/index.html). Sets up and builds first
# (quick when done already).
# Rerunning resumes: inputs already in a journal are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BIN=build/scheduler/parsimony
mkdir -p out
"$BIN" batch check examples/ -o out/check "$@"
"$BIN" batch sketch examples/*.png -o out/sketch "$@"
"$BIN" batch clipart examples/clipart/ -o out/clipart "$@"
"$BIN" report out/sketch --quiet
"$BIN" report out/clipart --quiet
echo "run: results in out/sketch/ (SVG curves), out/clipart/ (SVG layers), JSON reports beside them, and out/check/;"
echo "run: open out/sketch/index.html and out/clipart/index.html to see them beside their inputs"
