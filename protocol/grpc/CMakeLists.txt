# The gRPC transport behind protocol/cluster's interfaces: server, node clients, remote store.
add_library(lightbox_grpc_transport
  src/GrpcSupport.cpp
  src/GrpcServer.cpp
  src/GrpcClients.cpp
  src/RemoteStore.cpp
  src/MallocTuning.cpp)
target_include_directories(lightbox_grpc_transport PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_grpc_transport
  PUBLIC lightbox_cluster_api lightbox_brick
  PRIVATE lightbox_proto spdlog::spdlog Threads::Threads)

# lightbox-health: the probe for Kubernetes exec probes (the native gRPC probe has no TLS).
add_executable(lightbox-health tools/HealthProbe.cpp)
target_link_libraries(lightbox-health PRIVATE lightbox_grpc_transport CLI11::CLI11)
