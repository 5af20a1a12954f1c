#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Every source file of the tree names its licence in an SPDX line within its first two lines
# (after a shebang): C++, GLSL, Python, shell and CMake files, and the extensionless scripts.
set -euo pipefail
root=${1:?usage: licence_headers_test.sh SOURCE_DIR}
cd "$root"
missing=0
while IFS= read -r -d '' f; do
  if ! head -n 2 "$f" | grep -q "SPDX-License-Identifier: Apache-2.0"; then
    echo "licence_headers_test: $f: no SPDX-License-Identifier line in its first two lines" >&2
    missing=$((missing + 1))
  fi
done < <(find core cpu_reference host shaders tests tools scripts .ci CMakeLists.txt -type f \
  \( -name '*.cpp' -o -name '*.h' -o -name '*.glsl' -o -name '*.comp' -o -name '*.py' -o -name '*.sh' \
     -o -name CMakeLists.txt -o -path '.ci/run' -o -path 'tools/bench/run' \) -print0)
if [ "$missing" -gt 0 ]; then
  echo "licence_headers_test: $missing files without a licence line" >&2
  exit 1
fi
echo "licence_headers_test: every source file has its SPDX line"
