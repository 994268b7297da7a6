# The display emulator (a software HoloVizio) and its end-to-end tests.
if(NOT TARGET lightbox_dvi OR NOT TARGET lightbox_raycast)
  return()  # protocol/dvi or rendernode/raycast left out
endif()
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(lightbox_display_emulator STATIC DisplayEmulator.cpp)
target_include_directories(lightbox_display_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lightbox_display_emulator PUBLIC lightbox_dvi lightbox_display lightbox_raycast)

if(TARGET lightbox_compose)
  lightbox_add_gtest(emulator_test
    SOURCES EmulatorTest.cpp
    LIBS lightbox_display_emulator lightbox_compose ${OpenCV_LIBS} LABELS emulator TIMEOUT 900)
  target_include_directories(emulator_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_definitions(emulator_test PRIVATE LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()
