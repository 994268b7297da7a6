lightbox_add_gtest(raycast_test
  SOURCES RayBoxTest.cpp RayGenerationTest.cpp TransferFunctionTest.cpp AnalyticRenderTest.cpp
          RendererStabilityTest.cpp DenseVolumeTest.cpp ImageMappingTest.cpp
  LIBS lightbox_raycast lightbox_octree LABELS raycast unit TIMEOUT 300)
target_compile_definitions(raycast_test PRIVATE
  LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
