#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs what is missing, builds, and runs the whole test suite: release build first, then the
# Debug build with AddressSanitizer and UndefinedBehaviorSanitizer, then the readers' libFuzzer
# targets on a fixed set of generated inputs (scripts/fuzz.sh). `scripts/test.sh tsan` instead
# runs the loaders', streamer's, live build's and MPI tests under ThreadSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
if [ "${1:-}" = tsan ]; then
  scripts/build.sh tsan
  # TSAN_OPTIONS: the suppressions name uninstrumented libraries' internals only (tests/tsan.supp).
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/tests/tsan.supp"
  ctest --test-dir build-tsan -j "$(nproc)" --output-on-failure --timeout 600 \
    -R "Streaming|LiveBuild|BrickReader|MappedRead|Builder|Roundtrip|mpi_build|mpi_render|cli_render"
  exit
fi
# FLIP for the chart tooling's test; without it (no PyPI) that one test is skipped.
scripts/chart-deps.sh || echo "test.sh: chart tooling unavailable; its FLIP test will be skipped"
# Says loudly which tests were skipped and why (absent ../shared/data, no FLIP, no holes).
skipped_summary() {
  local dir=$1 log=$2 names
  names=$(grep -E "\(Skipped\)" "$log" | sed -E 's/^[[:space:]]*[0-9]+ - ([^ ]+).*/\1/' | sort -u || true)
  [ -n "$names" ] || return 0
  echo "test.sh: SKIPPED in the $flavour suite: $(echo $names)"
  echo "test.sh: why (from their output):"
  { grep -h -A1 -E ": Skipped$" "$dir/Testing/Temporary/LastTest.log" | grep -v -E ": Skipped$|^--$"
    grep -h -E "^SKIP: | absent" "$dir/Testing/Temporary/LastTest.log"
  } 2>/dev/null | sort -u | sed 's/^/  /' || true
}
for flavour in release asan; do
  echo "== $flavour build"
  scripts/build.sh "$flavour"
  dir=build; [ "$flavour" = asan ] && dir=build-asan
  echo "== $flavour tests"
  log=$dir/ctest-output.log
  export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1
  if ! ctest --test-dir "$dir" -j "$(nproc)" --output-on-failure --timeout 600 2>&1 | tee "$log"; then
    # LeakSanitizer's stop-the-world tracer can segfault as a process exits, after its test
    # passed and before any leak report (google/sanitizers#1353). Only then are the failed
    # tests run once more, and they must pass; any other failure stands.
    if grep -q "Tracer caught signal 11" "$log" && grep -q "LeakSanitizer has encountered a fatal error" "$log" &&
       ! grep -q -E "ERROR: (Address|Leak|UndefinedBehavior)Sanitizer|runtime error:|\[  FAILED  \]" "$log"; then
      # The tracer dies on a corrupt dynamic-TLS entry ("DTLS ... at 0x3067-..." with
      # LSAN_OPTIONS=log_threads=1; the EXR test does it every time on this machine's glibc), so
      # the rerun scans no TLS, with third-party TLS-held memory suppressed (tests/lsan_no_tls.supp).
      echo "test.sh: LeakSanitizer's tracer crashed (not a test failure); running the failed tests once more"
      LSAN_OPTIONS="use_tls=0:suppressions=$PWD/tests/lsan_no_tls.supp" \
        ctest --test-dir "$dir" --rerun-failed --output-on-failure --timeout 600
    else
      exit 1
    fi
  fi
  skipped_summary "$dir" "$log"
done
echo "== fuzz targets (libFuzzer, clang)"
scripts/fuzz.sh
