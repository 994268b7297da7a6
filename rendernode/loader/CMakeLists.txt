# Working-set selection of the adaptive loader: plain C++ over the brick store's node table
# and the display models (no GL); the GPU pool and the decode threads build on its result.
add_library(lightbox_loader
  src/ViewVolume.cpp
  src/WorkingSetSelector.cpp
)
target_include_directories(lightbox_loader PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_loader PUBLIC lightbox_raycast lightbox_brick lightbox_display)
