find_package(VTK 9.1 REQUIRED COMPONENTS IOImage CommonCore CommonDataModel)
lightbox_add_gtest(mpr_test SOURCES MprSectionTest.cpp
  LIBS lightbox_mpr lightbox_octree lightbox_brick lightbox_volume_api ${VTK_LIBRARIES}
  LABELS unit TIMEOUT 120)
add_dependencies(mpr_test lightbox-ingest)
