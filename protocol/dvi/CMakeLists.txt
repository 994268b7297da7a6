# The DVI channel frame of a light field (DVI.md): pure C++, no GL, no OpenCV, no gRPC.
find_package(ZLIB REQUIRED)  # crc32 of the header
add_library(lightbox_dvi
  src/Rgba8Image.cpp
  src/DviFrame.cpp
)
target_include_directories(lightbox_dvi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_dvi PUBLIC lightbox_display PRIVATE ZLIB::ZLIB PkgConfig::XXHASH)
