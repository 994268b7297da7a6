find_package(ZLIB REQUIRED)  # the engine CT test data is gzip'd raw
lightbox_add_gtest(raycast_test
  SOURCES RayBoxTest.cpp RayGenerationTest.cpp EndoscopeCameraTest.cpp EndoscopyRenderTest.cpp PixelCoherenceTest.cpp RayFrameTest.cpp TransferFunctionTest.cpp AnalyticRenderTest.cpp
          RendererStabilityTest.cpp DenseVolumeTest.cpp ImageMappingTest.cpp RealDataTest.cpp
  LIBS lightbox_raycast lightbox_octree ZLIB::ZLIB LABELS raycast unit TIMEOUT 300)
target_compile_definitions(raycast_test PRIVATE
  LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
# The GPU caster's CPU-side inputs (transfer-function table, parameter block): no GL needed.
lightbox_add_gtest(caster_params_test
  SOURCES CasterParamsTest.cpp
  LIBS lightbox_raycast LABELS raycast unit TIMEOUT 60)
target_compile_definitions(caster_params_test PRIVATE
  LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
