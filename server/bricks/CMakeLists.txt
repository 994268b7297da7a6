# The brick service's catalog: the stores of a data directory, by mmap, with a blob cache.
add_library(lightbox_bricks src/BrickLibrary.cpp)
target_include_directories(lightbox_bricks PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_bricks
  PUBLIC lightbox_cluster_api lightbox_brick
  PRIVATE spdlog::spdlog Threads::Threads)
