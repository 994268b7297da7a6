# The brick service benchmark (hand-run, not a ctest test). Included from tests/bench's
# CMakeLists.txt: include(${CMAKE_CURRENT_SOURCE_DIR}/cluster/brick_service_bench.cmake)
add_executable(brick_service_bench ${CMAKE_CURRENT_LIST_DIR}/brick_service_bench.cpp)
target_link_libraries(brick_service_bench PRIVATE
  lightbox_grpc_transport lightbox_bricks lightbox_brick CLI11::CLI11)
