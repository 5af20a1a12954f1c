# SPDX-License-Identifier: Apache-2.0
# Sourced by the mpirun tests, with bin (build/bin) set and the tool whose MPI support they need
# as $1: skips (77) without it, and sets up mpi(), a temporary folder, ok() and bad().
if ! command -v mpirun >/dev/null || ! "$bin/$1" --help | grep -q '^MPI: yes'; then
  echo "SKIP: $1 built without MPI or no mpirun (scripts/deps.sh installs libopenmpi-dev)"; exit 77
fi
[ "$(id -u)" -eq 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# The ASan build: OpenMPI keeps allocations until exit in plugins it has unloaded by then, so
# the leak checker can neither name nor suppress them; it stays on for one-process runs here and
# in the rest of the suite, and is off for the ranks only.
mpi() { local n=$1; shift; ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" mpirun -n "$n" --oversubscribe "$@"; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes+1)); }
bad() { echo "FAIL: $*"; fails=$((fails+1)); }
