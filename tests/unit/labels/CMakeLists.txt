find_package(DCMTK REQUIRED CONFIG)
find_package(ZLIB REQUIRED)

lightbox_add_gtest(labels_test
  SOURCES LabelFilesTest.cpp
  LIBS lightbox_labels lightbox_volume DCMTK::dcmdata nlohmann_json::nlohmann_json ZLIB::ZLIB
  LABELS labels TIMEOUT 300)

lightbox_add_gtest(label_surfaces_test
  SOURCES LabelSurfacesTest.cpp
  LIBS lightbox_labels lightbox_octree lightbox_brick
  LABELS unit TIMEOUT 120)
