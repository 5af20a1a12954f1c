# Shaders: GLSL -> SPIR-V by glslang at build time (an error fails the build with the GLSL line),
# embedded as C arrays; depfiles track the included files.
find_program(GLSLANG glslangValidator REQUIRED)
set(BT_SHADER_DIR ${PROJECT_SOURCE_DIR}/shaders)
set(BT_SPV_DIR ${CMAKE_CURRENT_BINARY_DIR}/shaders)
file(MAKE_DIRECTORY ${BT_SPV_DIR})
set(BT_SPV_HEADERS)
foreach(shader bricktree dense)
  set(out ${BT_SPV_DIR}/${shader}.spv.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${GLSLANG} -V --target-env vulkan1.1 -I${PROJECT_SOURCE_DIR}/core -I${BT_SHADER_DIR}
            --vn bt_spv_${shader} --depfile ${out}.d -o ${out} ${BT_SHADER_DIR}/${shader}.comp
    DEPENDS ${BT_SHADER_DIR}/${shader}.comp
    DEPFILE ${out}.d
    COMMENT "glslang ${shader}.comp"
    VERBATIM)
  list(APPEND BT_SPV_HEADERS ${out})
endforeach()

add_library(bt_vulkan STATIC vk_context.cpp vk_buffer.cpp vk_image.cpp compute_pipeline.cpp brick_pool.cpp streamer.cpp vulkan_renderer.cpp ${BT_SPV_HEADERS})
target_include_directories(bt_vulkan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bt_vulkan PUBLIC bt_core Vulkan::Vulkan Threads::Threads)
# Vulkan structs are written `VkFooInfo x{VK_STRUCTURE_TYPE_FOO}`: value-initialised, the rest
# zero, which is what the API expects; the warning would flag every one of them.
target_compile_options(bt_vulkan PRIVATE -Wno-missing-field-initializers)
