lightbox_add_gtest(brick_test SOURCES AtomicFileTest.cpp LIBS lightbox_brick LABELS unit TIMEOUT 60)
