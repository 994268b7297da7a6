lightbox_add_gtest(coordinator_test
  SOURCES AssignmentTest.cpp ClusterConfigTest.cpp CoordinatorTest.cpp
  LIBS lightbox_coordinator nlohmann_json::nlohmann_json
  LABELS coordinator unit TIMEOUT 120)
target_compile_definitions(coordinator_test PRIVATE LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
