# 3D mouse input (issue 5): SpaceMouse HID report decoding, motion mapping, libusb device with
# hot-plug, and replay of recorded reports. Pure C++ and libusb; no GL, no HTTP.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
add_library(lightbox_input
  src/SpaceMouseReport.cpp
  src/MotionMapper.cpp
  src/MotionSource.cpp
  src/ReportRecording.cpp
  src/ReplaySource.cpp
  src/SpaceMouseDevice.cpp
  src/SpaceMouseController.cpp
)
target_include_directories(lightbox_input PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_input
  PRIVATE PkgConfig::LIBUSB nlohmann_json::nlohmann_json spdlog::spdlog
  PUBLIC Threads::Threads)

add_executable(lightbox-spacemouse tools/SpaceMouseTool.cpp)
target_link_libraries(lightbox-spacemouse PRIVATE lightbox_input CLI11::CLI11 spdlog::spdlog)
