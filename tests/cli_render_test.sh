#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# bt-render end to end: a scene file re-rendered to the same image, bt-compare's exit codes,
# streaming to convergence, budgets, turntables and accumulation. Options and one-line errors:
# cli_options_test.sh.
. "$(dirname "$0")/cli_common.sh"
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/b.exr" --scene "$tmp/s.json" >/dev/null
check "scene file reproduces the image" '"$bin/bt-compare" "$tmp/a.exr" "$tmp/b.exr" >/dev/null'
"$bin/bt-render" "$raw" -o "$tmp/dense.exr" --scene "$tmp/s.json" >/dev/null
check "dense render equals the lossless bricktree render" '"$bin/bt-compare" "$tmp/a.exr" "$tmp/dense.exr" >/dev/null'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/c.exr" --scene "$tmp/s.json" --step 2 >/dev/null
check "a different step differs" '! "$bin/bt-compare" "$tmp/a.exr" "$tmp/c.exr" --diff "$tmp/d.png" >/dev/null'
check "difference image written" '[ -s "$tmp/d.png" ]'
check "tolerance accepts small differences" '"$bin/bt-compare" "$tmp/a.exr" "$tmp/c.exr" -t 1 >/dev/null'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/p.png" --scene "$tmp/s.json" >/dev/null
check "PNG written" '[ -s "$tmp/p.png" ]'
# Streaming: from the roots to convergence, equal to a preloaded render; budget and strategy.
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/st.exr" --scene "$tmp/s.json" --stats --strategy brick >"$tmp/st.log"
check "streamed render converges" 'grep -q "converged$" "$tmp/st.log" && grep -q "^frame 1 .*resident 1 " "$tmp/st.log"'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/stg.exr" --scene "$tmp/s.json" --staging --validation >/dev/null
check "staged upload gives the same image" '"$bin/bt-compare" "$tmp/pre.exr" "$tmp/stg.exr" -t 0 >/dev/null'
check "streamed image equals the preloaded one" '"$bin/bt-compare" "$tmp/pre.exr" "$tmp/st.exr" -t 0 >/dev/null'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/one.exr" --scene "$tmp/s.json" --frames 1 >"$tmp/one.log"
check "first frame only: roots, not converged" 'grep -q "streamed 1 frames.*not converged" "$tmp/one.log" && ! "$bin/bt-compare" "$tmp/pre.exr" "$tmp/one.exr" -t 0 >/dev/null'
# Turntable: K numbered views, streaming carried across them; view 1 is the plain render, view 3
# (half a turn) is not; each view equals the CPU reference of the same view.
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/turn.exr" --scene "$tmp/s.json" --orbit 4 >"$tmp/turn.log"
check "orbit writes exactly K numbered views" '[ "$(ls "$tmp" | grep -c "^turn_000[1-4].exr$")" -eq 4 ] && [ ! -e "$tmp/turn_0005.exr" ] && [ ! -e "$tmp/turn.exr" ]'
check "orbit view 1 is the unturned view" '"$bin/bt-compare" "$tmp/turn_0001.exr" "$tmp/pre.exr" -t 0 >/dev/null'
check "orbit view 3 is turned" '! "$bin/bt-compare" "$tmp/turn_0003.exr" "$tmp/pre.exr" -t 2e-3 >/dev/null'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/turncpu.exr" --scene "$tmp/s.json" --orbit 4 --cpu >/dev/null
views_match() { for v in 1 2 3 4; do "$bin/bt-compare" "$tmp/turn_000$v.exr" "$tmp/turncpu_000$v.exr" -t 2e-3 >/dev/null || return 1; done; }
check "orbit views equal the CPU reference's" views_match
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/lim.exr" --scene "$tmp/s.json" --budget 60K >"$tmp/lim.log"
check "small budget settles and says so" 'grep -q "limited by the pool budget" "$tmp/lim.log" && [ -s "$tmp/lim.exr" ]'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/acc.exr" --scene "$tmp/s.json" --accumulate 3 --stats >"$tmp/acc.log"
check "accumulation averages 3 jittered frames after convergence" 'grep -q "accumulated 3 .*converged" "$tmp/acc.log" && ! "$bin/bt-compare" "$tmp/pre.exr" "$tmp/acc.exr" -t 0 >/dev/null && "$bin/bt-compare" "$tmp/pre.exr" "$tmp/acc.exr" -t 0.2 >/dev/null'
# Twice more: a texel-buffer view kept by buffer handle once read freed memory in some of these
# frames (garbage pixels, one run in five); every run must now give the same image.
for k in 2 3; do "$bin/bt-render" "$tmp/f.btf" -o "$tmp/acc$k.exr" --scene "$tmp/s.json" --accumulate 3 >/dev/null; done
check "accumulated images are the same every run" '"$bin/bt-compare" "$tmp/acc.exr" "$tmp/acc2.exr" -t 0 >/dev/null && "$bin/bt-compare" "$tmp/acc.exr" "$tmp/acc3.exr" -t 0 >/dev/null'
finish
