find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
lightbox_add_gtest(dvi_test
  SOURCES DviFrameTest.cpp
  LIBS lightbox_dvi ${OpenCV_LIBS} LABELS dvi unit TIMEOUT 300)
target_include_directories(dvi_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

if(TARGET lightbox_compose)
  lightbox_add_gtest(compose_test
    SOURCES FrameComposerTest.cpp
    LIBS lightbox_compose LABELS dvi unit TIMEOUT 300)
  target_compile_definitions(compose_test PRIVATE LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()

if(TARGET lightbox_sinks)
  find_package(X11 REQUIRED)
  lightbox_add_gtest(sinks_test
    SOURCES SinksTest.cpp XvfbServer.cpp
    LIBS lightbox_sinks ${OpenCV_LIBS} X11::X11 LABELS dvi unit TIMEOUT 300)
  target_include_directories(sinks_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_definitions(sinks_test PRIVATE LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()
