# SPDX-License-Identifier: Apache-2.0
add_library(bt_reference STATIC dense_volume.cpp forest_sampler.cpp reference_renderer.cpp skip_rule.cpp)
target_include_directories(bt_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bt_reference PUBLIC bt_core)
