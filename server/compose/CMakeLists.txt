# DVI frames, quilts and plain images from one epoch's rendered images: pure C++ (the grey
# mapping of Float32 tiles is raycast's ImageMapping, so it equals the standalone writer's).
if(NOT TARGET lightbox_dvi OR NOT TARGET lightbox_raycast OR NOT TARGET lightbox_cluster_api)
  return()  # a module it builds on was left out
endif()
add_library(lightbox_compose src/FrameComposer.cpp)
target_include_directories(lightbox_compose PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_compose
  PUBLIC lightbox_dvi lightbox_display lightbox_cluster_api lightbox_raycast)
