#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `mpirun -n K bt-render` (sort-last, core/sort_last.h): each rank streams and renders one slab
# of the forest's trees, rank 0 blends the partials front to back; the image equals the
# one-process render within the differential tolerance (2e-3, tests/tolerance.h), streaming from
# the roots to convergence, for cameras on both sides of the slab axis and inside the volume
# (the slabs' order along the rays differs between them and within the inside view). Early ray
# termination is off in the scene (with it, a slab behind an opaque one adds the < 1% of light
# the one-process ray leaves out: docs/MPI.md). Modes that do not blend and too many ranks are
# one-line errors. Skipped (77) without MPI.
set -u
bin=$1
# shellcheck source=tests/mpi_common.sh
. "$(dirname "$0")/mpi_common.sh" bt-render

# 96 x 80 x 120 at N 4, D 2: a 6 x 5 x 8 grid of 16^3 trees, slabs along z.
"$bin/bt-synth" -o "$tmp/t.raw" --dims 96 80 120 --kind turbulence --type float32 >/dev/null || bad "synth"
"$bin/bt-build" "$tmp/t.raw" -o "$tmp/t.btf" -N 4 -D 2 -q --no-fsync || bad "build"
"$bin/bt-render" "$tmp/t.btf" -o "$tmp/s.png" --size 48 --height 40 --background 0.2 0.3 0.4 --save-scene "$tmp/s.json" >/dev/null || bad "scene"
sed -i 's/"termination": [0-9.e+-]*/"termination": 1.0/' "$tmp/s.json"
grep -q '"termination": 1.0' "$tmp/s.json" && ok || bad "scene without early termination"
cams=("--eye 150 -90 330 --center 48 40 60" "--eye 150 -90 -210 --center 48 40 60" "--eye 50 42 70 --center 60 30 20 --fov 100")
c=0
for cam in "${cams[@]}"; do
  # shellcheck disable=SC2086
  "$bin/bt-render" "$tmp/t.btf" -o "$tmp/one$c.exr" --scene "$tmp/s.json" $cam >/dev/null || bad "one-process render, camera $c"
  for n in 2 3; do
    # shellcheck disable=SC2086
    if mpi $n "$bin/bt-render" "$tmp/t.btf" -o "$tmp/mpi$c-$n.exr" --scene "$tmp/s.json" $cam >"$tmp/out" 2>"$tmp/err"; then
      grep -q "converged (rank 0 of $n, sort-last)" "$tmp/out" && ok || bad "camera $c, $n ranks: $(tail -1 "$tmp/out")"
      "$bin/bt-compare" "$tmp/one$c.exr" "$tmp/mpi$c-$n.exr" --tolerance 0.002 >"$tmp/cmp" 2>&1 && ok ||
        bad "camera $c, $n ranks differ from one process: $(tail -1 "$tmp/cmp")"
    else
      bad "camera $c, mpirun -n $n failed: $(grep bt-render "$tmp/err" | head -2)"
    fi
  done
  c=$((c + 1))
done
# A partial image alone is not the image: the comparison above can fail.
"$bin/bt-compare" "$tmp/one0.exr" "$tmp/one1.exr" --tolerance 0.002 >/dev/null 2>&1 && bad "cameras 0 and 1 render the same image" || ok

mpi 2 "$bin/bt-render" "$tmp/t.btf" -o "$tmp/mip.png" --size 16 --mode mip >/dev/null 2>"$tmp/err"; rc=$?
[ $rc -ne 0 ] && grep -q 'only --mode dvr' "$tmp/err" && ok || bad "MIP under mpirun: rc $rc, $(grep bt-render "$tmp/err" | head -1)"
[ ! -e "$tmp/mip.png" ] && ok || bad "MIP under mpirun wrote an image"
mpi 9 "$bin/bt-render" "$tmp/t.btf" -o "$tmp/nine.png" --size 16 >/dev/null 2>"$tmp/err"; rc=$?
[ $rc -ne 0 ] && grep -q '9 processes cannot share 8 layers of trees' "$tmp/err" && ok || bad "9 ranks: rc $rc, $(grep bt-render "$tmp/err" | head -1)"

echo "mpi_render: $passes passed, $fails failed"
[ $fails -eq 0 ]
