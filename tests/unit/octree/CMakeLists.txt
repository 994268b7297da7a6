lightbox_add_gtest(octree_test SOURCES OctreeBuilderTest.cpp LIBS lightbox_octree LABELS unit)
