# SPDX-License-Identifier: Apache-2.0
# One libFuzzer executable per reader of outside input (fuzz_input.cpp, BT_FUZZ_TARGET).
set(targets sidecar nrrd metaimage nifti tiff hdf5 scene tf png exr metadata)
set(i 1)
foreach(t ${targets})
  add_executable(fuzz_${t} fuzz_input.cpp)
  target_compile_definitions(fuzz_${t} PRIVATE BT_FUZZ_TARGET=${i})
  target_include_directories(fuzz_${t} PRIVATE ${PROJECT_SOURCE_DIR}/core/readers)
  target_link_libraries(fuzz_${t} PRIVATE bt_readers bt_image bt_core)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  math(EXPR i "${i} + 1")
endforeach()
