#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The C++ sources are laid out as .clang-format says. Layout differs between clang-format
# releases, so only the one Debian 12 ships (14, installed by scripts/deps.sh) judges; another
# skips (77) rather than failing a tree that is right for the project's own tool.
set -euo pipefail
root=${1:?usage: clang_format_test.sh SOURCE_DIR}
cd "$root"
if ! command -v clang-format >/dev/null; then
  echo "clang_format_test: clang-format not installed (scripts/deps.sh installs it): skipped"
  exit 77
fi
version=$(clang-format --version | sed -n 's/.*version \([0-9]*\)\..*/\1/p')
if [ "$version" != "14" ]; then
  echo "clang_format_test: clang-format $version, not 14 (Debian 12's): skipped"
  exit 77
fi
files=()
while IFS= read -r -d '' f; do files+=("$f"); done < <(find core cpu_reference host tests tools -type f \
  \( -name '*.cpp' -o -name '*.h' \) -print0)
bad=()
for f in "${files[@]}"; do
  if ! clang-format --dry-run --Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
done
if [ ${#bad[@]} -gt 0 ]; then
  for f in "${bad[@]}"; do echo "clang_format_test: $f: not as .clang-format lays it out (clang-format -i $f)" >&2; done
  exit 1
fi
echo "clang_format_test: ${#files[@]} C++ files as .clang-format lays them out"
