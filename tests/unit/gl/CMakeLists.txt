# GL module tests: they need an EGL OpenGL 4.5 core context (Mesa llvmpipe here and in CI).
lightbox_add_gtest(gl_test
  SOURCES HeadlessEglPlatformTest.cpp ShaderLibraryTest.cpp ComputeProgramTest.cpp
          BrickPoolTest.cpp
  LIBS lightbox_gl lightbox_octree
  LABELS gl TIMEOUT 300)
lightbox_embed_shaders(gl_test FUNCTION lightbox::test::glTestShaders
  FILES ${CMAKE_CURRENT_SOURCE_DIR}/shaders/fill_image.comp
        ${CMAKE_CURRENT_SOURCE_DIR}/shaders/pool_fetch.comp
        ${CMAKE_CURRENT_SOURCE_DIR}/shaders/pool_probe.comp
        ${CMAKE_CURRENT_SOURCE_DIR}/shaders/pool_label_probe.comp
        ${CMAKE_CURRENT_SOURCE_DIR}/shaders/subgroup_layout.comp)
# The GPU ray caster against the CPU reference and closed forms (llvmpipe here and in CI).
lightbox_add_gtest(gpu_render_test
  SOURCES VolumeRendererTest.cpp
  LIBS lightbox_gl lightbox_octree
  LABELS gl TIMEOUT 900)
target_compile_definitions(gpu_render_test PRIVATE
  LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
