# SPDX-License-Identifier: Apache-2.0
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(bt_tests
  test_util.cpp
  format_test.cpp roundtrip_test.cpp semantics_test.cpp lossy_test.cpp
  corruption_test.cpp builder_options_test.cpp live_build_test.cpp reference_test.cpp vulkan_test.cpp streaming_test.cpp modes_test.cpp sort_last_test.cpp large_volume_test.cpp stability_test.cpp pool_prefault_test.cpp mapped_read_test.cpp output_guard_test.cpp lod_check_test.cpp level_step_test.cpp gradient_test.cpp skip_rule_test.cpp adaptive_step_test.cpp skip_boxes_test.cpp)
target_link_libraries(bt_tests PRIVATE bt_core bt_reference bt_image bt_vulkan GTest::gtest_main)
target_compile_definitions(bt_tests PRIVATE
  BT_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets"
  BT_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
# GTEST_SKIP counts as skipped in ctest's summary (not as passed), so that a skipped test is seen.
gtest_discover_tests(bt_tests DISCOVERY_TIMEOUT 60 PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

add_test(NAME licence_headers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/licence_headers_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME clang_format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/clang_format_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(clang_format PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME cli_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_errors_test.sh ${CMAKE_BINARY_DIR}/bin)
add_test(NAME data_safety COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/data_safety_test.sh ${CMAKE_BINARY_DIR}/bin)
add_test(NAME cli_sample_roundtrip COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_roundtrip_test.sh
         ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/assets/volumes/md_water_density_nachr.raw)
foreach(part cli_render cli_options)
  add_test(NAME ${part} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${part}_test.sh ${CMAKE_BINARY_DIR}/bin
           ${PROJECT_SOURCE_DIR}/assets/volumes/md_water_density_nachr.raw ${PROJECT_SOURCE_DIR}/assets/tf/water_density.json)
endforeach()
add_test(NAME chart_flip_metric COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/flip_test.sh ${CMAKE_BINARY_DIR}/bin
         ${PROJECT_SOURCE_DIR}/assets/volumes/md_water_density_nachr.raw ${PROJECT_SOURCE_DIR}/tools/charts/image_error.py)
set_tests_properties(chart_flip_metric PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME readers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/readers_test.sh ${CMAKE_BINARY_DIR}/bin
         ${CMAKE_CURRENT_SOURCE_DIR}/data/make_reader_inputs.py ${PROJECT_SOURCE_DIR}/.venv-charts/bin/python)
set_tests_properties(readers PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME viewer_xvfb COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.sh ${CMAKE_BINARY_DIR}/bin
         ${PROJECT_SOURCE_DIR}/assets/volumes/md_water_density_nachr.raw ${PROJECT_SOURCE_DIR}/assets/tf/water_density.json)
set_tests_properties(viewer_xvfb PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME mpi_build COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi_build_test.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(mpi_build PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
add_test(NAME mpi_render COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi_render_test.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(mpi_render PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# The benchmark suite's quick mode end to end, so that no benchmark rots; not under the
# sanitizers, whose slowdown says nothing about the benchmarks.
if(NOT BT_SANITIZE)
  # In three parts that share one folder (each under a minute); the last writes RESULTS.md from all.
  foreach(part 1 2 3)
    add_test(NAME bench_quick_${part} COMMAND ${CMAKE_COMMAND} -E env BT_BIN=${CMAKE_BINARY_DIR}/bin
             bash ${PROJECT_SOURCE_DIR}/tools/bench/run --quick --part ${part} --out ${CMAKE_BINARY_DIR}/bench-quick)
    set_tests_properties(bench_quick_${part} PROPERTIES TIMEOUT 600 RESOURCE_LOCK bench_quick)
  endforeach()
  set_tests_properties(bench_quick_3 PROPERTIES DEPENDS "bench_quick_1;bench_quick_2")
endif()
add_test(NAME corrupt_forest COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/corrupt_forest_test.py ${CMAKE_BINARY_DIR}/bin)
