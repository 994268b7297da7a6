find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
lightbox_add_gtest(dvi_test
  SOURCES DviFrameTest.cpp
  LIBS lightbox_dvi ${OpenCV_LIBS} LABELS dvi unit TIMEOUT 300)
target_include_directories(dvi_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
