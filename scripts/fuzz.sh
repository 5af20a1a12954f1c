#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds the libFuzzer targets with Debian's clang (build-fuzz/) and runs each from its committed
# seed corpus and the kept crashers (tests/fuzz/regressions/TARGET/), for a fixed number of
# inputs with a fixed seed: every run of the same build tries the same inputs, so CI cannot fail
# on a crash that a slower or faster machine happened to reach (about 10 s a target here;
# BT_FUZZ_SCALE=K tries K times as many, for a longer search by hand). A crash, leak, hang or
# sanitizer report fails the run; the input that caused it is left in build-fuzz/crashes/TARGET/,
# to be committed as a regression once fixed.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v clang++ >/dev/null; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq clang >/dev/null
fi
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBT_FUZZ=ON >/dev/null
ninja -C build-fuzz -j "$(nproc)"
scale=${BT_FUZZ_SCALE:-1}
# Inputs per target: about 10 s each on a 2-core VM (OpenImageIO's TIFF and EXR readers are slow).
declare -A runs=([tiff]=800 [exr]=1000)
passed=0; failed=0
export ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
for t in sidecar nrrd metaimage nifti tiff hdf5 scene tf png exr metadata; do
  work=build-fuzz/corpus/$t crashes=build-fuzz/crashes/$t
  rm -rf "$work" "$crashes"; mkdir -p "$work" "$crashes" tests/fuzz/regressions/$t
  cp tests/fuzz/corpus/$t/* "$work"/ 2>/dev/null || true
  # Kept crashers first, each once: they must pass for good.
  if ls tests/fuzz/regressions/$t/* >/dev/null 2>&1 &&
     ! build-fuzz/bin/fuzz_$t -runs=0 tests/fuzz/regressions/$t/* >"$crashes/regressions.log" 2>&1; then
    echo "fuzz $t: a kept crasher fails again:"; tail -20 "$crashes/regressions.log"; failed=$((failed+1)); continue
  fi
  # Seeds with -seed fixed: the same inputs are tried on every run of the same build.
  n=$(( ${runs[$t]:-10000} * scale ))
  t0=$(date +%s)
  if build-fuzz/bin/fuzz_$t -seed=29 -runs="$n" -timeout=20 -rss_limit_mb=2048 -max_len=65536 \
       -artifact_prefix="$crashes/" "$work" >"$crashes/fuzz.log" 2>&1; then
    echo "fuzz $t: $n inputs in $(( $(date +%s) - t0 )) s, no crash"; passed=$((passed+1))
  else
    echo "fuzz $t: FAILED; inputs in $crashes (commit them to tests/fuzz/regressions/$t once fixed):"
    grep -E "ERROR|SUMMARY|runtime error|Test unit written" "$crashes/fuzz.log" | head -8; failed=$((failed+1))
  fi
done
echo "fuzz: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
