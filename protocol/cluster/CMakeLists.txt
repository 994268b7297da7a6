# The cluster contract in plain C++ (header only): no gRPC types.
add_library(lightbox_cluster_api INTERFACE)
target_include_directories(lightbox_cluster_api INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
