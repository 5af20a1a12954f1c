# SPDX-License-Identifier: Apache-2.0
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
add_library(bt_tool_common INTERFACE)
target_include_directories(bt_tool_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR} ${CLI11_INCLUDE_DIR})
target_link_libraries(bt_tool_common INTERFACE bt_core)

foreach(tool bt-build bt-info bt-extract bt-synth)
  string(REPLACE "-" "_" src ${tool})
  add_executable(${tool} ${src}.cpp)
  target_link_libraries(${tool} PRIVATE bt_tool_common nlohmann_json::nlohmann_json)
endforeach()
target_link_libraries(bt-build PRIVATE bt_readers)

add_executable(bt-render bt_render.cpp render_cli.cpp render_input.cpp render_output.cpp)
target_link_libraries(bt-render PRIVATE bt_tool_common bt_reference bt_image bt_vulkan bt_readers)
# MPI (OpenMPI from Debian) is optional: with it, `mpirun -n K bt-build` shares a build's trees
# among K processes and `mpirun -n K bt-render` renders slabs of trees sort-last
# (tools/mpi_group.h, docs/MPI.md); without it, or run alone, each is one process.
find_package(MPI COMPONENTS CXX QUIET)
foreach(tool bt-build bt-render)
  target_sources(${tool} PRIVATE mpi_group.cpp)
  if(MPI_CXX_FOUND)
    target_compile_definitions(${tool} PRIVATE BT_HAVE_MPI)
    target_link_libraries(${tool} PRIVATE MPI::MPI_CXX)
  endif()
endforeach()
if(MPI_CXX_FOUND)
  message(STATUS "MPI found: mpirun -n K bt-build / bt-render share a build or a frame among K processes")
else()
  message(STATUS "MPI not found: bt-build runs as one process (install libopenmpi-dev for mpirun builds)")
endif()
add_executable(bt-compare bt_compare.cpp)
target_link_libraries(bt-compare PRIVATE bt_tool_common bt_image)

add_executable(bt-bench-build bench/build_bench.cpp)
target_link_libraries(bt-bench-build PRIVATE bt_tool_common)

add_executable(bt-bench-reference bench/reference_bench.cpp)
target_link_libraries(bt-bench-reference PRIVATE bt_tool_common bt_reference)

add_executable(bt-bench-stream bench/stream_bench.cpp)
target_link_libraries(bt-bench-stream PRIVATE bt_tool_common bt_vulkan)

# The windowed viewer: GLFW for the window and input, presenting through a Vulkan swapchain.
find_package(glfw3 3.3 REQUIRED)
# Its panels: Dear ImGui with its GLFW and Vulkan backends, as Debian's libimgui-dev builds them.
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
add_executable(bt-view viewer/bt_view.cpp viewer/live_build.cpp viewer/presenter.cpp viewer/panels.cpp viewer/view_cli.cpp
                       viewer/window_input.cpp viewer/frame_log.cpp)
target_include_directories(bt-view PRIVATE viewer)
target_link_libraries(bt-view PRIVATE bt_tool_common bt_image bt_vulkan bt_readers glfw PkgConfig::IMGUI Vulkan::Vulkan)
target_compile_options(bt-view PRIVATE -Wno-missing-field-initializers)
