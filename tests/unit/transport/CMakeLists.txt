# The gRPC transport over loopback TLS, with credentials from deploy/make-dev-ca.sh.
lightbox_add_gtest(transport_test
  SOURCES BrickLibraryTest.cpp BrickServiceTest.cpp SecurityTest.cpp CoordinatorTransportTest.cpp
          NodeIdentityTest.cpp LimitsTest.cpp
  LIBS lightbox_grpc_transport lightbox_coordinator lightbox_bricks lightbox_octree lightbox_proto
  LABELS unit transport
  TIMEOUT 120)
target_compile_definitions(transport_test PRIVATE LIGHTBOX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(transport_test lightbox-health)
