lightbox_add_gtest(loader_test
  SOURCES WorkingSetSelectorTest.cpp
  LIBS lightbox_loader LABELS loader unit TIMEOUT 300)
target_compile_definitions(loader_test PRIVATE LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
# The test ingests the bundled CT with the command-line tool.
if(TARGET lightbox-ingest)
  add_dependencies(loader_test lightbox-ingest)
endif()
lightbox_add_gtest(loader_index_test
  SOURCES OctreeIndexTest.cpp
  LIBS lightbox_loader lightbox_octree LABELS loader unit TIMEOUT 300)

# The decode streamer and the residency table, on a small store the tests build in memory.
lightbox_add_gtest(loader_stream_test
  SOURCES BrickStreamerTest.cpp ResidencyTableTest.cpp
  LIBS lightbox_loader lightbox_octree LABELS loader unit TIMEOUT 120)
# The same on the bundled CT's light-field working set (ingested in the test).
lightbox_add_gtest(loader_stream_ct_test
  SOURCES BrickStreamerCtTest.cpp
  LIBS lightbox_loader LABELS loader unit TIMEOUT 300)
target_compile_definitions(loader_stream_ct_test PRIVATE
  LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
if(TARGET lightbox-ingest)
  add_dependencies(loader_stream_ct_test lightbox-ingest)
endif()
# Empty-space cells: ranges against trilinear reads and a brute-force scan.
lightbox_add_gtest(loader_cells_test
  SOURCES EmptySpaceCellsTest.cpp
  LIBS lightbox_loader LABELS loader unit TIMEOUT 60)
