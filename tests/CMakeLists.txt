# Test layout: tests/unit/<module>, tests/integration/<area>, tests/fuzz, tests/bench.
include(GoogleTest)

# lightbox_add_gtest(NAME SOURCES a.cpp ... LIBS lib ... [LABELS l ...] [TIMEOUT s])
function(lightbox_add_gtest name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main lightbox_testsupport)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  # gtest_discover_tests splits any ;-list inside PROPERTIES into separate arguments (the rest
  # then parse as property names), so every value here is a single string: the labels joined
  # by commas (ctest -L takes a regex, so -L unit still selects "raycast,unit"); the binary
  # folder reaches tests through LIGHTBOX_DEFAULT_BIN_DIR (lightbox_testsupport).
  string(REPLACE ";" "," labels "${T_LABELS}")
  gtest_discover_tests(${name}
    DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${labels}"
               ENVIRONMENT "LIGHTBOX_DATA_DIR=${LIGHTBOX_DATA_DIR}")
endfunction()

add_library(lightbox_testsupport INTERFACE)
target_include_directories(lightbox_testsupport INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(lightbox_testsupport INTERFACE
  LIGHTBOX_DEFAULT_DATA_DIR="${LIGHTBOX_DATA_DIR}" LIGHTBOX_DEFAULT_BIN_DIR="${CMAKE_BINARY_DIR}/bin")

foreach(dir unit/brick unit/octree unit/volume unit/dicom unit/labels unit/gl unit/display unit/raycast
            unit/loader unit/mpr unit/transport unit/coordinator unit/dvi unit/input unit/web unit/serverapp
            integration/ingest integration/pacs
            integration/node integration/cluster emulator fuzz bench browser)
  get_filename_component(module ${dir} NAME)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt AND NOT module IN_LIST LIGHTBOX_SKIP_MODULES)
    add_subdirectory(${dir})
  endif()
endforeach()
