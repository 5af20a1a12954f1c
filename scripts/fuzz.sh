#!/usr/bin/env bash
# Builds the libFuzzer targets with Debian's clang (build-fuzz/) and runs each for a bounded time
# (BT_FUZZ_SECONDS, default 10) from its committed seed corpus and the kept crashers
# (tests/fuzz/regressions/TARGET/). A crash, leak, hang or sanitizer report fails the run; the
# input that caused it is left in build-fuzz/crashes/TARGET/, to be committed as a regression.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v clang++ >/dev/null; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq clang >/dev/null
fi
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBT_FUZZ=ON >/dev/null
ninja -C build-fuzz -j "$(nproc)"
secs=${BT_FUZZ_SECONDS:-10}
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
  if build-fuzz/bin/fuzz_$t -seed=29 -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
       -artifact_prefix="$crashes/" "$work" >"$crashes/fuzz.log" 2>&1; then
    echo "fuzz $t: $(grep -o 'Done [0-9]* runs' "$crashes/fuzz.log" || echo done) in ${secs} s, no crash"; passed=$((passed+1))
  else
    echo "fuzz $t: FAILED; inputs in $crashes (commit them to tests/fuzz/regressions/$t once fixed):"
    grep -E "ERROR|SUMMARY|runtime error|Test unit written" "$crashes/fuzz.log" | head -8; failed=$((failed+1))
  fi
done
echo "fuzz: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
