find_package(VTK 9.1 REQUIRED COMPONENTS IOImage CommonCore CommonDataModel)
lightbox_add_gtest(ingest_cli_test SOURCES IngestCliTest.cpp
  LIBS lightbox_brick lightbox_volume_api ${VTK_LIBRARIES} nlohmann_json::nlohmann_json
  LABELS integration TIMEOUT 900)
add_dependencies(ingest_cli_test lightbox-ingest)
lightbox_add_gtest(ingest_pacs_test SOURCES IngestFromPacsTest.cpp
  LIBS lightbox_test_orthanc LABELS integration pacs TIMEOUT 600)
add_dependencies(ingest_pacs_test lightbox-ingest)
