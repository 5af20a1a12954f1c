#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The chart tooling's error metric: zero for identical images, positive and ordered for worse ones.
# Skipped (exit 77) when flip_evaluator is not installed (scripts/chart-deps.sh installs it).
set -eu
bin=$1 raw=$2 tool=$3
py=python3
[ -x "$(dirname "$tool")/../../.venv-charts/bin/python" ] && py="$(dirname "$tool")/../../.venv-charts/bin/python"
"$py" -c "import flip_evaluator, numpy" 2>/dev/null || { echo "SKIP: flip_evaluator not installed"; exit 77; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
"$bin/bt-render" "$raw" -o "$tmp/ref.png" --size 96 --save-scene "$tmp/s.json" >/dev/null
"$bin/bt-render" "$raw" -o "$tmp/same.png" --scene "$tmp/s.json" >/dev/null
"$bin/bt-render" "$raw" -o "$tmp/coarse.png" --scene "$tmp/s.json" --step 1.5 >/dev/null
"$bin/bt-render" "$raw" -o "$tmp/worse.png" --scene "$tmp/s.json" --step 4 >/dev/null
same=$("$py" "$tool" "$tmp/ref.png" "$tmp/same.png")
coarse=$("$py" "$tool" "$tmp/ref.png" "$tmp/coarse.png")
worse=$("$py" "$tool" "$tmp/ref.png" "$tmp/worse.png")
echo "same $same | step 1.5 $coarse | step 4 $worse"
"$py" - "$same" "$coarse" "$worse" <<'PY'
import sys
s, c, w = [list(map(float, a.split(","))) for a in sys.argv[1:]]
assert s[0] == 0 and s[2] == 0, "identical images must have zero error"
assert 0 < c[2] < w[2], "FLIP must grow with the step"
assert c[0] < w[0], "RMSE must grow with the step"
PY
echo "1 passed, 0 failed"
