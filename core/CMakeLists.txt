add_library(bt_core STATIC
  builder.cpp checksum.cpp dtype.cpp file_io.cpp forest.cpp interrupt.cpp metadata.cpp
  raw_volume.cpp synth.cpp tree_builder.cpp validate.cpp)
target_include_directories(bt_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bt_core PUBLIC TBB::tbb PRIVATE nlohmann_json::nlohmann_json PkgConfig::XXHASH)
