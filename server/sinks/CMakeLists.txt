# Output sinks: PNG files and the latest frame for the web preview (OpenCV), and GLFW windows
# for the DVI outputs. GlfwWindowSink.cpp is the only file outside rendernode/gl that calls GL.
if(NOT TARGET lightbox_compose)
  return()  # server/compose left out
endif()
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(OpenGL REQUIRED COMPONENTS OpenGL)
pkg_check_modules(GLFW3 REQUIRED IMPORTED_TARGET glfw3)
add_library(lightbox_sinks
  src/FrameSink.cpp
  src/PngDirectorySink.cpp
  src/LatestFrameSink.cpp
  src/GlfwWindowSink.cpp
)
target_include_directories(lightbox_sinks PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(lightbox_sinks SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(lightbox_sinks
  PUBLIC lightbox_compose
  PRIVATE lightbox_brick ${OpenCV_LIBS} PkgConfig::GLFW3 OpenGL::GL Threads::Threads)
