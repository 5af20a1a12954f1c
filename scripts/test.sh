#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite: release build first, then the
# Debug build with AddressSanitizer and UndefinedBehaviorSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
# FLIP for the chart tooling's test; without it (no PyPI) that one test is skipped.
scripts/chart-deps.sh || echo "test.sh: chart tooling unavailable; its FLIP test will be skipped"
for flavour in release asan; do
  echo "== $flavour build"
  scripts/build.sh "$flavour"
  dir=build; [ "$flavour" = asan ] && dir=build-asan
  echo "== $flavour tests"
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir "$dir" -j "$(nproc)" --output-on-failure --timeout 600
done
