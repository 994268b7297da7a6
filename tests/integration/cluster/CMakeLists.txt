lightbox_add_gtest(cluster_test SOURCES ClusterTest.cpp
  LIBS lightbox_dvi lightbox_sinks lightbox_display nlohmann_json::nlohmann_json
  LABELS integration cluster TIMEOUT 900)
target_compile_definitions(cluster_test PRIVATE LIGHTBOX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(cluster_test lightbox-server lightbox-node lightbox-ingest)
