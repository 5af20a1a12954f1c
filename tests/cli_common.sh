# SPDX-License-Identifier: Apache-2.0
# Shared by the bt-render end-to-end tests (cli_render_test.sh, cli_options_test.sh): a forest of
# the sample, its scene file and the preloaded image every other render is compared with.
set -u
bin=$1 raw=$2 tf=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
check() { if eval "$2"; then passes=$((passes+1)); else echo "FAIL: $1"; fails=$((fails+1)); fi; }
one_line_error() {  # CODE PATTERN CMD...
  local code=$1 pat=$2; shift 2
  "$@" >/dev/null 2>"$tmp/err"; local rc=$?
  [ "$rc" -eq "$code" ] && [ "$(grep -c . "$tmp/err")" -eq 1 ] && grep -q -- "$pat" "$tmp/err"
}
finish() { echo "$passes passed, $fails failed"; [ "$fails" -eq 0 ]; }
"$bin/bt-build" "$raw" -o "$tmp/f.btf" -q
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/a.exr" --tf "$tf" --size 48 --height 40 --save-scene "$tmp/s.json" >/dev/null
check "render writes the EXR" '[ -s "$tmp/a.exr" ]'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/pre.exr" --scene "$tmp/s.json" --preload >/dev/null
