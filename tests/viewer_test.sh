#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# bt-view under a virtual X display that this test starts and stops: a scripted camera (orbits,
# a pan, a zoom and a window resize), then a screenshot of the window's content, which must equal
# bt-render's image of the scene saved with it, every pixel, within the differential tolerance
# (tests/tolerance.h, 2e-3 linear); both run the same shader on the same device, so in practice
# the bytes are identical. A view that is off by one orbit step must fail the same comparison.
# Then the viewer's one-line errors. Exit 77 (skipped) when Xvfb is not installed.
set -u
bin=$1 raw=$2 tf=$3
command -v Xvfb >/dev/null || { echo "SKIP: Xvfb is not installed (scripts/deps.sh installs it)"; exit 77; }
tmp=$(mktemp -d)
xpid=
cleanup() { [ -n "$xpid" ] && kill "$xpid" 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
fails=0; passes=0
check() { if eval "$2"; then passes=$((passes+1)); else echo "FAIL: $1"; fails=$((fails+1)); fi; }

# Xvfb picks a free display itself and writes its number to fd 3 once it accepts connections
# (no race with another test doing the same).
# -noreset: by default the server resets when its last client leaves, and a client that
# connects during the reset (bt-view started right after another one quit, on a loaded
# machine) fails to open the display.
Xvfb -displayfd 3 -screen 0 1280x1024x24 -nolisten tcp -noreset 3>"$tmp/display" >"$tmp/xvfb.log" 2>&1 &
xpid=$!
for _ in $(seq 100); do [ -s "$tmp/display" ] && break; sleep 0.1; done
[ -s "$tmp/display" ] || { echo "FAIL: Xvfb did not start"; cat "$tmp/xvfb.log"; exit 1; }
export DISPLAY=":$(tr -d '[:space:]' <"$tmp/display")"

"$bin/bt-build" "$raw" -o "$tmp/f.btf" -q
cat >"$tmp/script.txt" <<'EOF'
# motion at reduced resolution, then a resize while streaming goes on
orbit 25 10
pan 0.05 -0.03
zoom 0.9
still 2
resize 200 150
orbit -12 4
EOF
validation=
[ -n "$(ls /usr/share/vulkan/explicit_layer.d/*validation* 2>/dev/null)" ] && validation=--validation
"$bin/bt-view" "$tmp/f.btf" --tf "$tf" --size 160 --height 120 --script "$tmp/script.txt" --accumulate 0 $validation \
  --screenshot "$tmp/shot.png" --screenshot-after 2 --quit --bench "$tmp/bench.csv" >"$tmp/view.log" 2>&1
rc=$?
check "viewer exits cleanly (status 0, no validation messages)" '[ $rc -eq 0 ] || { cat "$tmp/view.log"; false; }'
check "screenshot and its scene written" '[ -s "$tmp/shot.png" ] && [ -s "$tmp/shot.json" ]'
check "screenshot has the resized window's size" 'grep -q "screenshot .* (200x150)" "$tmp/view.log"'
check "first image reported" 'grep -q "first image" "$tmp/view.log"'
check "motion frames ran at reduced resolution" 'awk -F, "NR>1 && \$7==1 && \$6<1 {f=1} END {exit !f}" "$tmp/bench.csv"'
"$bin/bt-render" "$tmp/f.btf" --scene "$tmp/shot.json" -o "$tmp/ref.png" >/dev/null
check "window content equals bt-render of the saved scene, every pixel" '"$bin/bt-compare" "$tmp/shot.png" "$tmp/ref.png" -t 2e-3 >"$tmp/cmp.log" || { cat "$tmp/cmp.log"; false; }'
# The same scene one scripted orbit step back: the comparison has to see that.
python3 - "$tmp/shot.json" "$tmp/off.json" <<'EOF'
import json, math, sys
s = json.load(open(sys.argv[1]))
c, e = s["camera"]["center"], s["camera"]["eye"]
up = s["camera"]["up"]
a = math.radians(4)  # about the up axis (z here)
dx, dy = e[0] - c[0], e[1] - c[1]
assert up == [0.0, 0.0, 1.0], up
s["camera"]["eye"] = [c[0] + dx * math.cos(a) - dy * math.sin(a), c[1] + dx * math.sin(a) + dy * math.cos(a), e[2]]
json.dump(s, open(sys.argv[2], "w"))
EOF
"$bin/bt-render" "$tmp/f.btf" --scene "$tmp/off.json" -o "$tmp/off.png" >/dev/null
check "a view 4 degrees off fails the comparison" '! "$bin/bt-compare" "$tmp/shot.png" "$tmp/off.png" -t 2e-3 >/dev/null'

# The panels: drawn over the frame (a screenshot with them differs where they are and only
# there: the panel sits at the top left, 320 px wide), not in the screenshot itself (that one
# still equals bt-render), and gone with --no-ui.
"$bin/bt-view" "$tmp/f.btf" --tf "$tf" --size 640 --height 360 --accumulate 0 $validation --screenshot "$tmp/p.png" \
  --screenshot-after 1 --quit --ui-screenshot "$tmp/p_ui.png" >"$tmp/p.log" 2>&1; rc=$?
check "viewer with panels exits cleanly" '[ $rc -eq 0 ] && [ -s "$tmp/p_ui.png" ] || { cat "$tmp/p.log"; false; }'
"$bin/bt-render" "$tmp/f.btf" --scene "$tmp/p.json" -o "$tmp/p_ref.png" >/dev/null
check "the screenshot under the panels equals bt-render" '"$bin/bt-compare" "$tmp/p.png" "$tmp/p_ref.png" -t 2e-3 >/dev/null'
read -r p_in p_out < <(python3 "$(dirname "$0")/png_regions.py" "$tmp/p.png" "$tmp/p_ui.png" 0 0 340 360)
check "the panels are drawn over the frame, only where they are ($p_in inside, $p_out outside)" '[ "${p_in:-0}" -gt 5000 ] && [ "${p_out:-1}" -eq 0 ]'
"$bin/bt-view" "$tmp/f.btf" --tf "$tf" --size 640 --height 360 --accumulate 0 --no-ui --screenshot "$tmp/n.png" \
  --screenshot-after 1 --quit --ui-screenshot "$tmp/n_ui.png" >"$tmp/n.log" 2>&1; rc=$?
check "--no-ui: no window with panels to save is a one-line error" '[ $rc -eq 1 ] && grep -q "could not be read back" "$tmp/n.log"'

# One-line errors, non-zero status, no window needed for them.
# Another input format: built once into the cache (the forest bt-build makes), reused next time.
"$bin/bt-view" "$raw" --cache "$tmp/cache" --size 64 --accumulate 0 --screenshot "$tmp/raw.png" --screenshot-after 1 --quit >"$tmp/r1" 2>&1; rc=$?
cached=$(ls -d "$tmp"/cache/*.btf 2>/dev/null | head -1)
check "raw input is built into the cache in the background and shown" '[ $rc -eq 0 ] && grep -q "building a lossless forest.*showing it meanwhile" "$tmp/r1" && grep -q "bt-view: built [0-9]* trees" "$tmp/r1" && [ -s "$tmp/raw.png" ] || { cat "$tmp/r1"; false; }'
check "the cached forest is the one bt-build makes" '[ -n "$cached" ] && diff -r "$cached" "$tmp/f.btf" >/dev/null'
"$bin/bt-render" "$tmp/f.btf" --scene "$tmp/raw.json" -o "$tmp/raw_ref.png" >/dev/null
check "the screenshot after the background build equals bt-render of the built forest" '"$bin/bt-compare" "$tmp/raw.png" "$tmp/raw_ref.png" -t 2e-3 >"$tmp/rawcmp" || { cat "$tmp/rawcmp" "$tmp/r1"; false; }'
check "nothing is left of the build but the forest" '[ $(ls -A "$tmp/cache" | wc -l) -eq 1 ] || ls -A "$tmp/cache"'
"$bin/bt-view" "$raw" --cache "$tmp/cache_first" --build-first --size 64 --accumulate 0 --screenshot "$tmp/raw3.png" --screenshot-after 1 --quit >"$tmp/r3" 2>&1; rc=$?
check "--build-first builds before the window opens" '[ $rc -eq 0 ] && grep -q "building a lossless forest" "$tmp/r3" && ! grep -q "showing it meanwhile" "$tmp/r3" && diff -r "$tmp"/cache_first/*.btf "$tmp/f.btf" >/dev/null || { cat "$tmp/r3"; false; }'
"$bin/bt-view" "$raw" --cache "$tmp/cache" --size 64 --accumulate 0 --screenshot "$tmp/raw2.png" --screenshot-after 1 --quit >"$tmp/r2" 2>&1; rc=$?
check "a second start reuses it" '[ $rc -eq 0 ] && grep -q "using the forest built earlier" "$tmp/r2" && ! grep -q building "$tmp/r2"'
printf 'NRRD0004\ntype: complex\n' >"$tmp/bad.nrrd"
"$bin/bt-view" "$tmp/bad.nrrd" --cache "$tmp/cache" >"$tmp/e1" 2>&1; rc=$?
check "unreadable input: one-line error, nothing cached" '[ $rc -eq 1 ] && [ $(wc -l <"$tmp/e1") -eq 1 ] && grep -q "bad.nrrd: NRRD header" "$tmp/e1" && [ $(ls -d "$tmp"/cache/*.btf | wc -l) -eq 1 ]'
python3 - "$tmp/nan.raw" <<'EOF'
import json, struct, sys
n = 20
v = [float(i % 7) for i in range(n * n * n)]
v[n * n * n // 2] = float("nan")
open(sys.argv[1], "wb").write(struct.pack("<%df" % len(v), *v))
json.dump({"dims": [n, n, n], "dtype": "float32"}, open(sys.argv[1][:-4] + ".json", "w"))
EOF
"$bin/bt-view" "$tmp/nan.raw" --cache "$tmp/cache_nan" --size 64 --accumulate 0 --screenshot-after 1 --quit >"$tmp/e6" 2>&1; rc=$?
check "a background build that fails: its one-line error, status 1, nothing cached" '[ $rc -eq 1 ] && grep -q "nan.raw: NaN at voxel (0, 0, 10)" "$tmp/e6" && [ -z "$(ls -A "$tmp/cache_nan")" ] || { cat "$tmp/e6"; ls -A "$tmp/cache_nan"; false; }'
printf 'orbit 1\n' >"$tmp/bad.txt"
"$bin/bt-view" "$tmp/f.btf" --script "$tmp/bad.txt" >"$tmp/e2" 2>&1; rc=$?
check "bad script line named" '[ $rc -eq 1 ] && grep -q "bad.txt:1: orbit needs two numbers" "$tmp/e2"'
"$bin/bt-view" "$tmp/f.btf" --quit >"$tmp/e3" 2>&1; rc=$?
check "--quit without --screenshot-after" '[ $rc -eq 1 ] && grep -q "needs --screenshot-after" "$tmp/e3"'
"$bin/bt-view" "$tmp/f.btf" --frobnicate >"$tmp/e4" 2>&1; rc=$?
check "unknown option is a usage error" '[ $rc -eq 2 ]'
DISPLAY= "$bin/bt-view" "$tmp/f.btf" >"$tmp/e5" 2>&1; rc=$?
check "no display: one-line error" '[ $rc -eq 1 ] && [ $(wc -l <"$tmp/e5") -eq 1 ] && grep -q "cannot open a window" "$tmp/e5" || { cat "$tmp/e5"; false; }'

echo "viewer: $passes passed, $fails failed"
[ $fails -eq 0 ]
