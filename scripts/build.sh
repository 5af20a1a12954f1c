#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Configures and builds one flavour: release (default) into build/, asan into build-asan/, or
# tsan (ThreadSanitizer) into build-tsan/.
set -euo pipefail
cd "$(dirname "$0")/.."
flavour=${1:-release}
case "$flavour" in
  release) dir=build; args=(-DCMAKE_BUILD_TYPE=Release) ;;
  asan) dir=build-asan; args=(-DCMAKE_BUILD_TYPE=Debug -DBT_SANITIZE=ON) ;;
  tsan) dir=build-tsan; args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DBT_TSAN=ON) ;;
  *) echo "build.sh: unknown flavour '$flavour' (release, asan, tsan)" >&2; exit 2 ;;
esac
werror=OFF; [ "${CI:-}" = "true" ] && werror=ON
cmake -S . -B "$dir" -G Ninja -DBT_WERROR=$werror "${args[@]}" >/dev/null
ninja -C "$dir" -j "$(nproc)"
