# The coordinator: cluster file, node registry, epochs, assignment, frame assembly, failover.
# Pure C++: it implements lightbox::cluster::CoordinatorService; the gRPC transport calls it.
add_library(lightbox_coordinator
  src/ClusterConfig.cpp
  src/Assignment.cpp
  src/Coordinator.cpp
)
target_include_directories(lightbox_coordinator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_coordinator
  PUBLIC lightbox_cluster_api lightbox_display Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json spdlog::spdlog)
