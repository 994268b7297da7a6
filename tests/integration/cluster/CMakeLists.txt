lightbox_add_gtest(cluster_test SOURCES ClusterTest.cpp
  LIBS lightbox_dvi lightbox_sinks lightbox_display nlohmann_json::nlohmann_json
  LABELS integration cluster TIMEOUT 900)
target_compile_definitions(cluster_test PRIVATE LIGHTBOX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(cluster_test lightbox-server lightbox-node lightbox-ingest)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(OpenSSL REQUIRED)
lightbox_add_gtest(server_web_test SOURCES ServerWebTest.cpp
  LIBS lightbox_dvi lightbox_sinks lightbox_display nlohmann_json::nlohmann_json
       PkgConfig::HTTPLIB OpenSSL::SSL OpenSSL::Crypto ${OpenCV_LIBS}
  LABELS integration cluster web TIMEOUT 900)
target_include_directories(server_web_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(server_web_test PRIVATE LIGHTBOX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(server_web_test lightbox-server lightbox-node lightbox-ingest)

# The Kubernetes credentials as deploy/k8s/README.md makes them, against the manifests.
add_test(NAME k8s_credentials
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/k8s_credentials_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(k8s_credentials PROPERTIES LABELS "integration,cluster" TIMEOUT 120)
