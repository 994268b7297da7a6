# The adaptive loader: plain C++ over the brick store's node table and the display models
# (no GL). Working-set selection, the decode streamer and the pool's residency table; the GL
# side drives them each frame.
add_library(lightbox_loader
  src/ViewVolume.cpp
  src/WorkingSetSelector.cpp
  src/OctreeIndex.cpp
  src/BrickStreamer.cpp
  src/ResidencyTable.cpp
  src/EmptySpaceCells.cpp
)
# "shaders/OctreeIndexLayout.h": the index layout is one text shared with the GLSL caster.
target_include_directories(lightbox_loader PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(lightbox_loader PUBLIC lightbox_raycast lightbox_brick lightbox_display
  Threads::Threads)
