lightbox_add_gtest(brick_test SOURCES AtomicFileTest.cpp BrickStoreFileTest.cpp LIBS lightbox_brick
                   LABELS unit TIMEOUT 60)

lightbox_add_gtest(brick_surface_test SOURCES SurfaceChannelTest.cpp
  LIBS lightbox_brick lightbox_octree lightbox_volume_api LABELS unit TIMEOUT 60)
