#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the Debian 12 packages Bricktree needs, only those that are missing.
# Each package and why it is here:
#   cmake, ninja-build, g++, pkg-config  - the build
#   libtbb-dev            - oneTBB: parallel builder and reference renderer
#   libxxhash-dev         - XXH3 checksums per level block of the forest format
#   nlohmann-json3-dev    - JSON metadata, sidecars, scenes, transfer functions
#   libgtest-dev          - the unit and differential tests
#   libglm-dev            - vector math shared by camera and renderers
#   libpng-dev            - PNG output and input (every tool's image), without OpenImageIO's start cost
#   libopenimageio-dev    - EXR output, TIFF stacks and other image types, in the formats module
#                           (libbt_formats.so, loaded on first use: core/module.h)
#   libcli11-dev          - command-line parsing with clear errors for unknown options
#   libvulkan-dev         - the Vulkan loader and headers (host/)
#   mesa-vulkan-drivers   - lavapipe, Vulkan on the CPU: the device the renderer runs on here
#   glslang-tools         - GLSL -> SPIR-V at build time (shaders/)
#   vulkan-validationlayers - the Khronos validation layer, on in the tests
#   python3-numpy         - test-data tooling
#   libglfw3-dev          - bt-view's window and input (GLFW 3.3)
#   xvfb, xauth           - a virtual X display for the viewer's tests (xvfb-run)
#   libimgui-dev          - bt-view's panels and transfer-function editor (Dear ImGui 1.86 with its
#                           GLFW and Vulkan backends built in)
#   zlib1g-dev            - gzip/zlib-compressed inputs (NRRD gzip, MetaImage zlib, .nii.gz)
#   libhdf5-dev           - HDF5 input datasets (the C library; hyperslab reads stream big ones), in
#                           the formats module too
#   libopenmpi-dev, openmpi-bin - MPI (OpenMPI) for `mpirun -n K bt-build`: ranks share the trees
#                           of a build; optional in CMake, but installed so that its tests run
#   clang                 - libFuzzer (with its sanitizers) for the readers' fuzz targets
#                           (tests/fuzz, scripts/fuzz.sh); GCC has no coverage-guided fuzzer
#   libclang-rt-14-dev    - clang 14's sanitizer and libFuzzer runtimes: in Debian 12 a package
#                           of their own, which `clang` does not pull in (without it the fuzz
#                           targets fail to link on a fresh machine)
#   clang-format          - the C++ sources' one layout (.clang-format), checked by the ctest
#                           `clang_format`
set -euo pipefail
pkgs=(cmake ninja-build g++ pkg-config libtbb-dev libxxhash-dev nlohmann-json3-dev libgtest-dev
      libglm-dev libpng-dev libopenimageio-dev libcli11-dev python3-numpy
      libvulkan-dev mesa-vulkan-drivers glslang-tools vulkan-validationlayers libglfw3-dev xvfb xauth
      zlib1g-dev libhdf5-dev libimgui-dev libopenmpi-dev openmpi-bin clang libclang-rt-14-dev clang-format)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "deps: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
