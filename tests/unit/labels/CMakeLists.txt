find_package(DCMTK REQUIRED CONFIG)
find_package(ZLIB REQUIRED)

lightbox_add_gtest(labels_test
  SOURCES LabelFilesTest.cpp
  LIBS lightbox_labels lightbox_volume DCMTK::dcmdata nlohmann_json::nlohmann_json ZLIB::ZLIB
  LABELS labels TIMEOUT 300)
