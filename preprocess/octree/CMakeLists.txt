# Octree building: downsampling, Sobel gradients, brick encoding, streaming pipeline.
find_package(TBB REQUIRED)
add_library(lightbox_octree
  OctreeBuilder.cpp
  LevelDownsample.cpp
  SobelGradient.cpp
)
target_include_directories(lightbox_octree PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(lightbox_octree PUBLIC lightbox_brick lightbox_volume_api PRIVATE TBB::tbb)
# The per-voxel loops are the ingest's hot path; -O3 lets GCC vectorise them.
target_compile_options(lightbox_octree PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3> -fno-math-errno)
