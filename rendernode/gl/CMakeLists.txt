# The only module that links EGL and OpenGL: headless platform, shader programs, brick pool.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)

set(LIGHTBOX_EMBED_SHADERS_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/EmbedShaders.cmake
    CACHE INTERNAL "")

# lightbox_embed_shaders(<target> FUNCTION <ns::fn> FILES <abs paths...>)
# Adds to <target> a generated source defining std::span<const gl::EmbeddedShader> ns::fn().
function(lightbox_embed_shaders target)
  cmake_parse_arguments(E "" "FUNCTION" "FILES" ${ARGN})
  string(MAKE_C_IDENTIFIER "${E_FUNCTION}" stem)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${stem}.cpp)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${out} -DFUNCTION=${E_FUNCTION} "-DFILES=${E_FILES}"
            -P ${LIGHTBOX_EMBED_SHADERS_SCRIPT}
    DEPENDS ${E_FILES} ${LIGHTBOX_EMBED_SHADERS_SCRIPT}
    COMMENT "Embedding shaders for ${target}" VERBATIM)
  target_sources(${target} PRIVATE ${out})
endfunction()

file(GLOB LIGHTBOX_SHADER_FILES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/../shaders/*.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/../shaders/*.glsl
  ${CMAKE_CURRENT_SOURCE_DIR}/../shaders/*.h)

add_library(lightbox_gl
  HeadlessEglPlatform.cpp
  GlError.cpp
  ShaderLibrary.cpp
  ComputeProgram.cpp
  GlObjects.cpp
  BrickPool.cpp
  CasterTuning.cpp
  VolumeRenderer.cpp
)
lightbox_embed_shaders(lightbox_gl FUNCTION lightbox::shaders::builtinShaders
  FILES ${LIGHTBOX_SHADER_FILES})
# Headers are included as "gl/..." and "shaders/..." (the GLSL/C++ shared layouts).
target_include_directories(lightbox_gl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
# GL types appear in the public API (GlObjects.h); EGL stays private to the platform class.
target_link_libraries(lightbox_gl
  PUBLIC lightbox_brick lightbox_loader lightbox_raycast OpenGL::OpenGL
  PRIVATE OpenGL::EGL spdlog::spdlog)
target_compile_definitions(lightbox_gl PUBLIC GL_GLEXT_PROTOTYPES)
