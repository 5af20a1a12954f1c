add_library(bt_core STATIC
  brick_reader.cpp builder.cpp checksum.cpp dtype.cpp file_io.cpp forest.cpp interrupt.cpp metadata.cpp
  raw_volume.cpp volume_reader.cpp scene.cpp image_compare.cpp synth.cpp tf_culling.cpp trace.cpp tree_builder.cpp validate.cpp)
target_include_directories(bt_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bt_core PUBLIC TBB::tbb glm::glm PRIVATE nlohmann_json::nlohmann_json PkgConfig::XXHASH ZLIB::ZLIB)

# Image files through OpenImageIO, kept apart so the builder tools do not link it.
add_library(bt_image STATIC image_io.cpp)
target_link_libraries(bt_image PUBLIC bt_core PRIVATE PkgConfig::OIIO)
# Bundled transfer-function presets (load_transfer_function("NAME")); BT_PRESET_DIR overrides.
target_compile_definitions(bt_core PRIVATE BT_PRESET_DIR="${PROJECT_SOURCE_DIR}/assets/tf/presets")

# Input formats (NRRD, MetaImage, NIfTI-1, TIFF via OpenImageIO, HDF5), for the tools that read
# volumes; the format library and the renderers do not need them.
add_library(bt_readers STATIC readers/open_volume.cpp readers/nrrd.cpp readers/metaimage.cpp readers/nifti.cpp
  readers/tiff.cpp readers/hdf5.cpp)
target_include_directories(bt_readers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/readers)
target_link_libraries(bt_readers PUBLIC bt_core PRIVATE PkgConfig::OIIO PkgConfig::HDF5 ZLIB::ZLIB)
