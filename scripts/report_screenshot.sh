#!/usr/bin/env bash
# Regenerates docs/images/batch_report.png, the README's picture of
# `parsimony report`: a sketch batch over examples/*.png and one file that is
# not an image (so the page shows a failure), its page screenshotted by
# headless Chromium. Needs the build (scripts/setup.sh) and chromium;
# PARSIMONY=path/to/parsimony picks another binary.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
BIN=$(realpath "${PARSIMONY:-build/scheduler/parsimony}")
OUT="$ROOT/docs/images/batch_report.png"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir "$work/in"
cp examples/*.png "$work/in/"
printf 'meeting notes, saved as .png by mistake\n' > "$work/in/notes.png"
# Relative paths, so that the page names in/... and not the temporary directory.
cd "$work"
status=0
"$BIN" batch sketch in -o batch --quiet --threads 2 2>batch.err || status=$?
if [ "$status" -ne 1 ]; then
  cat batch.err >&2
  echo "report_screenshot: expected the batch to fail notes.png alone (exit 1), got $status" >&2
  exit 1
fi
"$BIN" report batch --quiet
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --force-device-scale-factor=1 \
  --window-size=1000,1250 --screenshot="$work/shot.png" "file://$work/batch/index.html" \
  >/dev/null 2>&1
cp "$work/shot.png" "$OUT"
echo "report_screenshot: wrote $OUT ($(stat -c %s "$OUT") bytes)"
