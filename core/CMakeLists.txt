# SPDX-License-Identifier: Apache-2.0
add_library(bt_core STATIC
  brick_reader.cpp builder.cpp checksum.cpp dtype.cpp file_io.cpp forest.cpp interrupt.cpp metadata.cpp page_populate.cpp mapped_copy.cpp
  output_guard.cpp raw_volume.cpp src_type.cpp standin.cpp volume_reader.cpp volume_scan.cpp scene.cpp image_compare.cpp synth.cpp sort_last.cpp step_class.cpp tf_culling.cpp trace.cpp tree_builder.cpp validate.cpp)
target_include_directories(bt_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bt_core PUBLIC TBB::tbb glm::glm PRIVATE nlohmann_json::nlohmann_json PkgConfig::XXHASH ZLIB::ZLIB)

# Image files: PNG through libpng; EXR (and any other type OpenImageIO reads) through the formats
# module below, loaded on first use.
add_library(bt_image STATIC image_io.cpp png_io.cpp)
target_link_libraries(bt_image PUBLIC bt_core PRIVATE bt_module PNG::PNG)

# The formats module (module.h): OpenImageIO and HDF5 in a shared module that the tools dlopen
# only when a file needs them, instead of paying their ~250 libraries at every start.
add_library(bt_module STATIC module.cpp)
target_include_directories(bt_module PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(bt_module PRIVATE BT_MODULE_BUILD_DIR="${CMAKE_BINARY_DIR}/bin")
target_link_libraries(bt_module PUBLIC ${CMAKE_DL_LIBS})
# dtype.cpp, src_type.cpp and header_text.cpp: pure functions, compiled in here too (the tools' copies are not
# visible to a module).
add_library(bt_formats MODULE module_entry.cpp readers/tiff.cpp readers/hdf5.cpp dtype.cpp src_type.cpp readers/header_text.cpp)
target_include_directories(bt_formats PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/readers)
target_link_libraries(bt_formats PRIVATE PkgConfig::OIIO PkgConfig::HDF5 glm::glm)
# Only its entry points are visible; everything it needs must be inside it or in its libraries.
set_target_properties(bt_formats PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin CXX_VISIBILITY_PRESET hidden
                                            VISIBILITY_INLINES_HIDDEN ON)
if(NOT BT_FUZZ)  # clang's static sanitizer runtimes leave their symbols to the executable
  target_link_options(bt_formats PRIVATE -Wl,--no-undefined)
endif()
add_dependencies(bt_module bt_formats)
# Bundled transfer-function presets (load_transfer_function("NAME")); BT_PRESET_DIR overrides.
target_compile_definitions(bt_core PRIVATE BT_PRESET_DIR="${PROJECT_SOURCE_DIR}/assets/tf/presets")

# Input formats (NRRD, MetaImage, NIfTI-1, TIFF via OpenImageIO, HDF5), for the tools that read
# volumes; the format library and the renderers do not need them.
add_library(bt_readers STATIC readers/open_volume.cpp readers/nrrd.cpp readers/metaimage.cpp readers/nifti.cpp
  readers/header_text.cpp readers/module_readers.cpp)
target_include_directories(bt_readers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/readers)
target_link_libraries(bt_readers PUBLIC bt_core PRIVATE bt_module ZLIB::ZLIB)
