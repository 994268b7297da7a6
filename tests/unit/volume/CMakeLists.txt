find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel IOImage)
find_package(ZLIB REQUIRED)

lightbox_add_gtest(volume_raw_test
  SOURCES RawVolumeTest.cpp
  LIBS lightbox_volume nlohmann_json::nlohmann_json ZLIB::ZLIB
  LABELS volume TIMEOUT 300)

lightbox_add_gtest(volume_vtk_test
  SOURCES VtkVolumeTest.cpp
  LIBS lightbox_volume ${VTK_LIBRARIES} ZLIB::ZLIB
  LABELS volume TIMEOUT 300)

lightbox_add_gtest(volume_vdb_test
  SOURCES VdbVolumeTest.cpp
  LIBS lightbox_volume lightbox::openvdb
  LABELS volume TIMEOUT 300)
