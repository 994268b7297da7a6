lightbox_add_gtest(brick_test SOURCES AtomicFileTest.cpp BrickStoreFileTest.cpp LIBS lightbox_brick
                   LABELS unit TIMEOUT 60)
