cmake_minimum_required(VERSION 3.25)
project(Lightbox VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(LIGHTBOX_BUILD_TESTS "Build the test suite" ON)
option(LIGHTBOX_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
# Developer convenience: leave out modules by folder name while they are being written.
set(LIGHTBOX_SKIP_MODULES "" CACHE STRING "Module folders to leave out of the build")
set(LIGHTBOX_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Shared test data (DICOM, volumes)")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(LIGHTBOX_BUILD_FUZZ)
  # Coverage for libFuzzer and sanitizers in every library the fuzz targets link.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)

# One target per module; each folder's CMakeLists says what it may link.
add_subdirectory(protocol)
add_subdirectory(preprocess)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/rendernode/CMakeLists.txt)
  add_subdirectory(rendernode)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()

if(LIGHTBOX_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
