#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `mpirun -n K bt-build` (tools/mpi_group.h, core/build_group.h): builds by 1, 2 and 3 ranks are
# byte-identical to the one-process build, on a volume whose rows of trees cost very different
# amounts (a third dense, the rest a hole of the sparse file, border trees cut short); a NaN
# found by one rank is one line naming the voxel, exit 1, nothing left behind; a rank killed
# mid-build fails the whole build with no forest at the output; an existing output is refused
# once. Skipped (77) when bt-build has no MPI or mpirun is missing.
set -u
bin=$1
# shellcheck source=tests/mpi_common.sh
. "$(dirname "$0")/mpi_common.sh" bt-build

# 150 x 140 x 300 float32: z < 100 from a synthetic volume, the rest a hole of the file.
"$bin/bt-synth" -o "$tmp/src.raw" --dims 150 140 300 --kind turbulence --type float32 >/dev/null || bad "synth"
plane=$((150 * 140 * 4))
dd if="$tmp/src.raw" of="$tmp/v.raw" bs=$plane count=100 status=none || bad "dd"
truncate -s $((plane * 300)) "$tmp/v.raw"
sed 's/src.raw/v.raw/' "$tmp/src.json" > "$tmp/v.json"
opts=(-N 4 -D 3 --out-type uint16 --no-fsync -q)
"$bin/bt-build" "$tmp/v.raw" -o "$tmp/plain.btf" "${opts[@]}" || bad "plain build"
for n in 1 2 3; do
  if mpi $n "$bin/bt-build" "$tmp/v.raw" -o "$tmp/mpi$n.btf" "${opts[@]}" 2>"$tmp/err$n"; then
    if diff -r "$tmp/plain.btf" "$tmp/mpi$n.btf" >/dev/null; then ok; else bad "mpirun -n $n: forest differs from the plain build"; fi
  else
    bad "mpirun -n $n failed: $(head -3 "$tmp/err$n")"
  fi
done
# The summary says how many ranks built it.
mpi 2 "$bin/bt-build" "$tmp/v.raw" -o "$tmp/said.btf" -N 4 -D 3 --no-fsync >"$tmp/out" 2>/dev/null
grep -q 'each of 2 MPI ranks' "$tmp/out" && ok || bad "summary does not name the ranks: $(tail -1 "$tmp/out")"
[ "$(grep -c 'bt-build:.*->' "$tmp/out")" -eq 1 ] && ok || bad "more than one rank printed a summary"

# A NaN in the dense part: whichever rank reads it says so, in the one-process build's words.
cp "$tmp/v.raw" "$tmp/nan.raw"; sed 's/v.raw/nan.raw/' "$tmp/v.json" > "$tmp/nan.json"
printf '\x00\x00\xc0\x7f' | dd of="$tmp/nan.raw" bs=4 seek=$(( (50 * 140 + 70) * 150 + 140 )) conv=notrunc status=none
"$bin/bt-build" "$tmp/nan.raw" -o "$tmp/nan1.btf" -N 4 -D 3 -q 2>"$tmp/want"
mpi 3 "$bin/bt-build" "$tmp/nan.raw" -o "$tmp/nan.btf" -N 4 -D 3 -q 2>"$tmp/got"; rc=$?
[ $rc -ne 0 ] && ok || bad "NaN: exit 0"
grep -q 'NaN at voxel (140, 70, 50)' "$tmp/want" && ok || bad "plain NaN error: $(cat "$tmp/want")"
[ "$(grep -c '^bt-build:' "$tmp/got")" -eq 1 ] && grep -qF "$(cat "$tmp/want")" "$tmp/got" && ok ||
  bad "NaN under mpirun: want one line '$(cat "$tmp/want")', got: $(grep '^bt-build' "$tmp/got")"
ls -d "$tmp"/nan.btf* >/dev/null 2>&1 && bad "NaN build left $(ls -d "$tmp"/nan.btf*)" || ok

# A rank killed once it has written a tree (test hook): the build fails, no forest appears.
BT_TEST_KILL_RANK=1 mpi 2 "$bin/bt-build" "$tmp/v.raw" -o "$tmp/killed.btf" "${opts[@]}" >/dev/null 2>&1; rc=$?
[ $rc -ne 0 ] && ok || bad "killed rank: exit 0"
[ ! -e "$tmp/killed.btf" ] && ok || bad "killed rank: $tmp/killed.btf exists"
"$bin/bt-info" "$tmp/killed.btf" >/dev/null 2>&1 && bad "killed rank: bt-info opens the output" || ok
# What the killed job left behind (rank 0's temporary folder, if it was killed too) goes with the
# next build of the same output, once the job's processes are gone (mpirun may return first).
for _ in $(seq 100); do pgrep -f -- "-o $tmp/killed.btf" >/dev/null || break; sleep 0.1; done
"$bin/bt-build" "$tmp/v.raw" -o "$tmp/killed.btf" "${opts[@]}" >/dev/null 2>&1 && "$bin/bt-info" "$tmp/killed.btf" >/dev/null 2>&1 &&
  ! ls -d "$tmp"/killed.btf.partial-* >/dev/null 2>&1 && ok || bad "rebuild after the killed job: $(ls -d "$tmp"/killed.btf* | tr '\n' ' ')"

# An existing output is refused once (by rank 0), and the others say nothing.
mpi 3 "$bin/bt-build" "$tmp/v.raw" -o "$tmp/mpi2.btf" "${opts[@]}" 2>"$tmp/exists"; rc=$?
[ $rc -ne 0 ] && [ "$(grep -c 'already exists' "$tmp/exists")" -eq 1 ] && [ "$(grep -c '^bt-build:' "$tmp/exists")" -eq 1 ] && ok ||
  bad "existing output: rc $rc, $(grep '^bt-build' "$tmp/exists")"

echo "mpi_build: $passes passed, $fails failed"
[ $fails -eq 0 ]
