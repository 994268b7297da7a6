# Linked MPR sections for the endoscopy view: plain C++ over the store reader (no GL).
add_library(lightbox_mpr
  src/SectionGeometry.cpp
  src/SectionRenderer.cpp
)
target_include_directories(lightbox_mpr PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_mpr PUBLIC lightbox_display lightbox_brick)
