# The GLSL/C++ shared layouts as a header-only target: plain C++ (no GL), so the CPU-side
# parameter packing in rendernode/raycast uses the same structs as the shaders. The .comp and
# .glsl files themselves are embedded by rendernode/gl.
add_library(lightbox_shader_layouts INTERFACE)
target_include_directories(lightbox_shader_layouts INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
