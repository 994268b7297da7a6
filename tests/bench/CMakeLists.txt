# Hand-run benchmarks: NOT ctest tests (numbers go in docs/benchmarks, never in timed tests).
# Works two ways: inside the main build once tests/CMakeLists.txt adds `add_subdirectory(bench)`,
# or standalone (`cmake -S tests/bench -B build-bench-standalone`), which pulls in the project.
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.25)
  project(LightboxBench LANGUAGES C CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
  endif()
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  set(LIGHTBOX_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../.. lightbox)
endif()

find_package(PkgConfig REQUIRED)
# Imported targets are directory-scoped: standalone, the project's finds are not visible here.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
pkg_check_modules(BENCH_LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(BENCH_LZO REQUIRED IMPORTED_TARGET lzo2)
pkg_check_modules(BENCH_BLOSC REQUIRED IMPORTED_TARGET blosc)
if(NOT TARGET PkgConfig::ZSTD)
  pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
endif()

add_executable(compression_bench compression_bench.cpp)
target_link_libraries(compression_bench PRIVATE
  lightbox_brick lightbox_dicom lightbox_volume
  PkgConfig::ZSTD PkgConfig::BENCH_LZ4 PkgConfig::BENCH_LZO PkgConfig::BENCH_BLOSC
  CLI11::CLI11 nlohmann_json::nlohmann_json)
include(${CMAKE_CURRENT_SOURCE_DIR}/cluster/brick_service_bench.cmake)
