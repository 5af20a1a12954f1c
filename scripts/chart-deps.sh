#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Chart and data tooling only (never the render path): numpy and matplotlib from Debian, FLIP from
# PyPI (flip-evaluator) into a virtual environment at .venv-charts that sees the system packages.
# The readers' test writes its inputs with independent libraries: nibabel, h5py, tifffile from
# Debian; pynrrd and SimpleITK (MetaImage) from PyPI, which Debian 12 does not package. VTK
# (python3-vtk9) and Xvfb for tools/bench/vtk_compare.py, issue 9's yardstick: VTK's CPU ray caster.
# vulkan-tools: vulkaninfo, which names the Vulkan device in docs/RESULTS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
missing=()
for p in python3-venv python3-matplotlib python3-numpy python3-nibabel python3-h5py python3-tifffile python3-vtk9 xvfb xauth vulkan-tools; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
[ -x .venv-charts/bin/python ] || /usr/bin/python3 -m venv --system-site-packages .venv-charts
.venv-charts/bin/python -c "import flip_evaluator" 2>/dev/null || .venv-charts/bin/pip install -q flip-evaluator
.venv-charts/bin/python -c "import nrrd, SimpleITK" 2>/dev/null || .venv-charts/bin/pip install -q pynrrd SimpleITK
echo "chart tooling ready: .venv-charts/bin/python tools/charts/image_error.py A.png B.png"
