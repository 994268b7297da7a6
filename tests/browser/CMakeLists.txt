# Browser tests of the control page (issue 5): node's test runner with playwright-core driving
# Debian's Chromium against real lightbox-server, lightbox-node and Orthanc processes.
# deploy/install-deps.sh installs node, chromium and `npm ci --prefix tests/browser`.
if(NOT TARGET lightbox-server OR NOT TARGET lightbox-node OR NOT TARGET lightbox-ingest)
  return()
endif()
find_program(LIGHTBOX_NODE_EXECUTABLE node REQUIRED)
add_test(NAME browser_control_page
  COMMAND ${LIGHTBOX_NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/control-page.test.mjs
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(browser_control_page PROPERTIES
  LABELS "browser"
  TIMEOUT 600
  # Chromium, two llvmpipe nodes and Orthanc fill both cores: nothing else alongside.
  RUN_SERIAL TRUE
  ENVIRONMENT "LIGHTBOX_BIN_DIR=$<TARGET_FILE_DIR:lightbox-server>;LIGHTBOX_SOURCE_DIR=${PROJECT_SOURCE_DIR};LIGHTBOX_DATA_DIR=${LIGHTBOX_DATA_DIR};PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1")
