# PACS retrieval against a real Orthanc. Reusable by other tests:
#   lightbox_test_orthanc       OrthancServer.h (header only, no DCMTK)
#   lightbox_test_dicom_facts   DicomFileFacts.h: UIDs, transfer syntax, PixelData read by DCMTK
find_package(DCMTK REQUIRED CONFIG)

add_library(lightbox_test_orthanc INTERFACE)
target_include_directories(lightbox_test_orthanc INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lightbox_test_orthanc INTERFACE lightbox_testsupport)

add_library(lightbox_test_dicom_facts STATIC DicomFileFacts.cpp)
target_include_directories(lightbox_test_dicom_facts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lightbox_test_dicom_facts
  PUBLIC lightbox_test_orthanc
  PRIVATE DCMTK::dcmdata DCMTK::oflog DCMTK::ofstd)

lightbox_add_gtest(pacs_storage_contexts_test
  SOURCES StorageContextsTest.cpp
  LIBS lightbox_pacs DCMTK::dcmdata DCMTK::ofstd
  LABELS pacs
  TIMEOUT 60)

lightbox_add_gtest(pacs_stalled_peer_test
  SOURCES StalledPeerTest.cpp
  LIBS lightbox_pacs lightbox_test_orthanc DCMTK::dcmnet DCMTK::dcmdata DCMTK::oflog DCMTK::ofstd
  LABELS pacs
  TIMEOUT 60)

lightbox_add_gtest(pacs_client_test
  SOURCES PacsClientTest.cpp
  LIBS lightbox_pacs lightbox_test_orthanc lightbox_test_dicom_facts
  LABELS pacs integration
  TIMEOUT 180)
