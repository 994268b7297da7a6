lightbox_add_gtest(display_test SOURCES DisplayConfigTest.cpp SceneTest.cpp
                   LIBS lightbox_display LABELS raycast unit TIMEOUT 60)
target_compile_definitions(display_test PRIVATE
  LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
