lightbox_add_gtest(server_app_test
  SOURCES SceneDriverTest.cpp IngestJobsTest.cpp
  LIBS lightbox_server_app lightbox_display nlohmann_json::nlohmann_json
  LABELS unit server TIMEOUT 120)
target_compile_definitions(server_app_test PRIVATE LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
add_dependencies(server_app_test lightbox-ingest)
