# libFuzzer targets need clang; CI builds them in a separate clang tree (tests/fuzz/run-fuzz.sh).
if(LIGHTBOX_BUILD_FUZZ)
  add_executable(fuzz_store_reader StoreReaderFuzz.cpp)
  target_link_libraries(fuzz_store_reader PRIVATE lightbox_brick)
  target_compile_options(fuzz_store_reader PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_store_reader PRIVATE -fsanitize=fuzzer,address,undefined)
  # The control page's request parsing path and the scene reader (run-web-fuzz.sh).
  add_executable(fuzz_scene_json SceneJsonFuzz.cpp)
  target_link_libraries(fuzz_scene_json PRIVATE lightbox_display)
  set(web_fuzz_targets fuzz_scene_json)
  if(TARGET lightbox_web)
    add_executable(fuzz_http_request HttpRequestFuzz.cpp)
    target_link_libraries(fuzz_http_request PRIVATE lightbox_web)
    list(APPEND web_fuzz_targets fuzz_http_request)
  endif()
  foreach(t ${web_fuzz_targets})
    target_compile_options(${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()

# In the normal tree: a short fuzzing run in CI, seeded with real stores.
if(NOT LIGHTBOX_BUILD_FUZZ AND TARGET lightbox-ingest)
  add_test(NAME fuzz_store_reader_short
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-fuzz.sh 30 $<TARGET_FILE:lightbox-ingest>)
  set_tests_properties(fuzz_store_reader_short PROPERTIES LABELS fuzz TIMEOUT 600
    ENVIRONMENT "LIGHTBOX_FUZZ_BUILD=${CMAKE_BINARY_DIR}/fuzz-clang"
    RESOURCE_LOCK fuzz-clang-tree)
endif()
if(NOT LIGHTBOX_BUILD_FUZZ AND TARGET lightbox_web)
  add_test(NAME fuzz_web_short COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-web-fuzz.sh 10)
  set_tests_properties(fuzz_web_short PROPERTIES LABELS fuzz TIMEOUT 900
    ENVIRONMENT "LIGHTBOX_FUZZ_BUILD=${CMAKE_BINARY_DIR}/fuzz-clang"
    RESOURCE_LOCK fuzz-clang-tree)
endif()
