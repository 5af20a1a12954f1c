#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# No command destroys what it did not make, reads a FIFO for ever, or outlives a signal by more
# than a second: each case as a user would meet it, through the tools themselves.
set -u
umask 022
bin=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes+1)); }
bad() { echo "FAIL: $*"; fails=$((fails+1)); }
# refused PATTERN CMD...: exit 1 and one stderr line matching PATTERN, within 20 s
refused() {
  local pat=$1; shift
  timeout 20 "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$? lines
  lines=$(grep -c . "$tmp/err")
  if [ "$rc" -eq 1 ] && [ "$lines" -eq 1 ] && grep -q -- "$pat" "$tmp/err"; then ok; else
    bad "$* -> rc=$rc, stderr ($lines lines): $(head -c 400 "$tmp/err")"; fi
}
fingerprint() { (cd "$1" && find . -print0 | sort -z | xargs -0 ls -ld --time-style=+%s.%N | awk '{print $1, $5, $6, $7}'; find . -type f -print0 | sort -z | xargs -0 -r md5sum) 2>/dev/null; }

mkdir -p "$tmp/proj"
"$bin/bt-synth" -o "$tmp/proj/vol.raw" --dims 24 20 16 --type float32 >/dev/null || bad "synth"
echo "keep me" >"$tmp/proj/notes.txt"
before=$(fingerprint "$tmp/proj")
# The reported case: the output is the folder that holds the input.
refused "holds the input" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/proj" --force -q
refused "holds the input" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/proj/" --force -q
refused "lies inside the input" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/proj/vol.raw/f.btf" -q
[ "$(fingerprint "$tmp/proj")" = "$before" ] && ok || bad "the input folder changed"

# --force replaces a forest or an empty folder, nothing else.
mkdir -p "$tmp/photos" "$tmp/empty"; echo x >"$tmp/photos/a.jpg"; echo x >"$tmp/plain.btf"
refused "not a Bricktree forest" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/photos" --force -q
refused "not a folder" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/plain.btf" --force -q
[ -f "$tmp/photos/a.jpg" ] && [ "$(cat "$tmp/plain.btf")" = x ] && ok || bad "a refused output changed"
"$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/empty" --force -q && [ -f "$tmp/empty/forest.json" ] && ok || bad "build into an empty folder"
"$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/f.btf" -N 4 -q || bad "build"
refused "already exists" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/f.btf" -N 2 -q
"$bin/bt-info" "$tmp/f.btf" | grep -q "N = 4," && ok || bad "the first forest was replaced without --force"
"$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/f.btf" -N 2 -q --force && "$bin/bt-info" "$tmp/f.btf" --validate >/dev/null && ok || bad "--force over a forest"
# Two builds to one new output at once: exactly one succeeds, and what stands there is a forest.
"$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/race.btf" -N 2 -q 2>"$tmp/race1" & p1=$!
"$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/race.btf" -N 4 -q 2>"$tmp/race2" & p2=$!
wait $p1; r1=$?; wait $p2; r2=$?
if [ $((r1 == 0)) -ne $((r2 == 0)) ] && "$bin/bt-info" "$tmp/race.btf" --validate >/dev/null; then ok
elif [ $r1 -ne 0 ] && [ $r2 -ne 0 ]; then bad "race: both failed: $(cat "$tmp/race1" "$tmp/race2")"
elif [ $r1 -eq 0 ] && [ $r2 -eq 0 ]; then
  # Legitimate only if one finished before the other began checking: then the second must have failed.
  bad "race: both builds succeeded"
else bad "race: no valid forest"; fi
ls -A "$tmp" | grep -q -E "partial|\.old-|tmp-" && bad "leftovers: $(ls -A "$tmp")" || ok

# bt-extract: its two outputs (raw, sidecar) never meet each other or an input.
refused "another output" "$bin/bt-extract" "$tmp/f.btf" -o "$tmp/v.json"
[ ! -e "$tmp/v.json" ] && ok || bad "bt-extract wrote v.json"
refused "lies inside the input" "$bin/bt-extract" "$tmp/f.btf" -o "$tmp/f.btf/x.raw"
"$bin/bt-extract" "$tmp/f.btf" -o "$tmp/x.raw" >/dev/null || bad "extract"
refused "already exists (use --force" "$bin/bt-extract" "$tmp/f.btf" -o "$tmp/x.raw"
"$bin/bt-extract" "$tmp/f.btf" -o "$tmp/x.raw" --force >/dev/null && ok || bad "extract --force"
echo '{"note": "mine"}' >"$tmp/y.json"; echo raw >"$tmp/y.raw"
refused "not a raw file's sidecar" "$bin/bt-extract" "$tmp/f.btf" -o "$tmp/y.raw" --force
[ "$(cat "$tmp/y.raw")" = raw ] && ok || bad "a refused bt-extract replaced y.raw"
refused "already exists (use --force" "$bin/bt-synth" -o "$tmp/proj/vol.raw" --dims 2 2 2

# bt-render: an image, scene or table is written only where one of its own kind stands.
cp "$tmp/proj/vol.json" "$tmp/sidecar_copy.json"
refused "lies inside the input" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/f.btf/x.png" --size 8
refused "not a scene" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/r.png" --size 8 --save-scene "$tmp/sidecar_copy.json"
echo "a,b" >"$tmp/mine.csv"
refused "not a table this tool wrote" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/r.png" --size 8 --stats "$tmp/mine.csv"
echo "text" >"$tmp/notes.png"
refused "not a png image" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/notes.png" --size 8
[ "$(cat "$tmp/notes.png")" = text ] && [ "$(cat "$tmp/mine.csv")" = "a,b" ] && ok || bad "a refused render changed a file"
refused "is an input" "$bin/bt-compare" "$tmp/r0.png" "$tmp/r0.png" --diff "$tmp/r0.png"
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/r.png" --size 8 >/dev/null && "$bin/bt-render" "$tmp/f.btf" -o "$tmp/r.png" --size 8 >/dev/null &&
  [ "$(stat -c %a "$tmp/r.png")" = 644 ] && ok || bad "re-render over its own image"

# FIFOs and folders where files belong: refused at once, never a hang.
mkfifo "$tmp/fifo.raw"
refused "is a FIFO" "$bin/bt-build" "$tmp/fifo.raw" -o "$tmp/g.btf" --dims 2 2 2 --type uint8 -q
cp -r "$tmp/f.btf" "$tmp/h.btf"; rm "$tmp/h.btf/tree_000000.json"; mkfifo "$tmp/h.btf/tree_000000.json"
refused "is a FIFO" "$bin/bt-info" "$tmp/h.btf"
refused "is a FIFO" "$bin/bt-render" "$tmp/h.btf" -o "$tmp/h.png" --size 8
echo '{}' >"$tmp/dir_sc.json"; rm "$tmp/dir_sc.json"; mkdir "$tmp/dir_sc.json"
refused "is a folder" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/g.btf" --sidecar "$tmp/dir_sc.json" -q

# The same rules for the same data: a raw volume rendered as it is follows the builder's NaN/Inf
# rule and gets the default scene of the forest built from it losslessly.
cp "$tmp/proj/vol.raw" "$tmp/inf.raw"; cp "$tmp/proj/vol.json" "$tmp/inf.json"
python3 -c "import struct,sys; f=open(sys.argv[1],'r+b'); f.seek(4*(1+24*(2+20*3))); f.write(struct.pack('<f', float('inf')))" "$tmp/inf.raw"
refused "infinite value at voxel (1, 2, 3)" "$bin/bt-render" "$tmp/inf.raw" -o "$tmp/inf.png" --size 8
refused "infinite value at voxel (1, 2, 3)" "$bin/bt-build" "$tmp/inf.raw" -o "$tmp/inf.btf" -q
"$bin/bt-render" "$tmp/inf.raw" -o "$tmp/inf.png" --size 8 --nan-value 0 >/dev/null && ok || bad "--nan-value"
"$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/same.btf" -q
"$bin/bt-render" "$tmp/proj/vol.raw" -o "$tmp/same_raw.png" --size 24 --save-scene "$tmp/same_raw.json" >/dev/null
"$bin/bt-render" "$tmp/same.btf" -o "$tmp/same_forest.png" --size 24 --save-scene "$tmp/same_forest.json" >/dev/null
python3 - "$tmp/same_raw.json" "$tmp/same_forest.json" <<'PY' && ok || bad "raw and forest default scenes differ"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
a["source"] = b["source"] = None
sys.exit(0 if a == b else 1)
PY
# --size overrides a scene's image size (keeping its aspect); --height then sets the height.
"$bin/bt-render" "$tmp/same.btf" -o "$tmp/sz.png" --scene "$tmp/same_raw.json" --size 12 --save-scene "$tmp/sz.json" >/dev/null
grep -q '"width": 12' "$tmp/sz.json" && grep -q '"height": 12' "$tmp/sz.json" && ok || bad "--size with --scene"
"$bin/bt-render" "$tmp/same.btf" -o "$tmp/sz.png" --scene "$tmp/same_raw.json" --size 12 --height 6 --save-scene "$tmp/sz.json" >/dev/null
grep -q '"height": 6' "$tmp/sz.json" && ok || bad "--height with --scene"
# Numbers from outside that do not fit are refused, not wrapped or defaulted.
refused "more than 2^63 bytes" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/big.btf" --dims 1 1 4611686018427387920 --type float32 -q
refused "is too large" "$bin/bt-build" "$tmp/proj/vol.raw" -o "$tmp/big.btf" --memory 1e30 -q
refused "is too large" "$bin/bt-render" "$tmp/same.btf" -o "$tmp/big.png" --budget 1e30 --size 8
refused "step must lie in" "$bin/bt-render" "$tmp/same.btf" -o "$tmp/big.png" --step 1e-9 --size 8
refused "tolerance must be" "$bin/bt-compare" "$tmp/same_raw.png" "$tmp/same_forest.png" -t nan

# SIGTERM and SIGINT end a tool within about a second, even in a long CPU-reference frame.
for sig in TERM INT; do
  "$bin/bt-render" "$tmp/f.btf" -o "$tmp/sig.png" --cpu --size 4000 --step 0.05 >/dev/null 2>&1 & pid=$!
  sleep 1
  t0=$(date +%s%N); kill -$sig $pid; wait $pid; rc=$?; t1=$(date +%s%N)
  took=$(( (t1 - t0) / 1000000 ))
  # 1 s by design; 3 s allowed for a loaded machine (sanitizers, other work).
  if [ $rc -ne 0 ] && [ $took -lt 3000 ] && [ ! -e "$tmp/sig.png" ] && ! ls -A "$tmp" | grep -q "tmp-"; then ok
  else bad "SIG$sig: rc=$rc after ${took} ms, left: $(ls -A "$tmp" | grep -E 'sig|tmp-' | tr '\n' ' ')"; fi
done
echo "$passes passed, $fails failed"
[ $fails -eq 0 ]
