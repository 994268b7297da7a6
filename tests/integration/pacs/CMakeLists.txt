# PACS retrieval against a real Orthanc. OrthancServer.h is reusable: link lightbox_test_orthanc.
find_package(DCMTK REQUIRED CONFIG)

add_library(lightbox_test_orthanc INTERFACE)
target_include_directories(lightbox_test_orthanc INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lightbox_test_orthanc INTERFACE lightbox_testsupport)

lightbox_add_gtest(pacs_storage_contexts_test
  SOURCES StorageContextsTest.cpp
  LIBS lightbox_pacs DCMTK::dcmdata DCMTK::ofstd
  LABELS pacs
  TIMEOUT 60)

lightbox_add_gtest(pacs_client_test
  SOURCES PacsClientTest.cpp DicomFileFacts.cpp
  LIBS lightbox_pacs lightbox_test_orthanc DCMTK::dcmdata DCMTK::oflog DCMTK::ofstd
  LABELS pacs integration
  TIMEOUT 180)
