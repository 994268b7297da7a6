find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
lightbox_add_gtest(node_cli_test SOURCES NodeCliTest.cpp
  LIBS lightbox_brick nlohmann_json::nlohmann_json ${OpenCV_LIBS}
  LABELS integration TIMEOUT 900)
target_include_directories(node_cli_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# The shipped displays and presets, read from the source tree.
target_compile_definitions(node_cli_test PRIVATE
  LIGHTBOX_SOURCE_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../../config")
add_dependencies(node_cli_test lightbox-node lightbox-ingest)
