# libFuzzer targets need clang; CI builds them in a separate clang tree (tests/fuzz/run-fuzz.sh).
if(LIGHTBOX_BUILD_FUZZ)
  add_executable(fuzz_store_reader StoreReaderFuzz.cpp)
  target_link_libraries(fuzz_store_reader PRIVATE lightbox_brick)
  target_compile_options(fuzz_store_reader PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_store_reader PRIVATE -fsanitize=fuzzer,address,undefined)
endif()

# In the normal tree: a short fuzzing run in CI, seeded with real stores.
if(NOT LIGHTBOX_BUILD_FUZZ AND TARGET lightbox-ingest)
  add_test(NAME fuzz_store_reader_short
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-fuzz.sh 30 $<TARGET_FILE:lightbox-ingest>)
  set_tests_properties(fuzz_store_reader_short PROPERTIES LABELS fuzz TIMEOUT 600
    ENVIRONMENT "LIGHTBOX_FUZZ_BUILD=${CMAKE_BINARY_DIR}/fuzz-clang")
endif()
