if(NOT TARGET lightbox_web)
  return()
endif()
find_package(OpenSSL REQUIRED)
lightbox_add_gtest(web_accounts_test SOURCES AccountStoreTest.cpp SessionStoreTest.cpp AuditLogTest.cpp
  LIBS lightbox_web PkgConfig::SODIUM LABELS web TIMEOUT 120)
lightbox_add_gtest(web_server_test SOURCES WebServerTest.cpp
  LIBS lightbox_web PkgConfig::HTTPLIB OpenSSL::SSL OpenSSL::Crypto spdlog::spdlog
  LABELS web TIMEOUT 300)
target_compile_definitions(web_server_test PRIVATE LIGHTBOX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Hostile clients over raw TLS: bodies of every framing, slow heads, connection floods, suites.
lightbox_add_gtest(web_http_limits_test SOURCES HttpLimitsTest.cpp
  LIBS lightbox_web OpenSSL::SSL OpenSSL::Crypto LABELS web TIMEOUT 120)
target_compile_definitions(web_http_limits_test PRIVATE LIGHTBOX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The page's pose maths and transfer-function point model, in node's own test runner (no
# browser, no npm packages).
find_program(LIGHTBOX_NODE_EXECUTABLE node)
if(LIGHTBOX_NODE_EXECUTABLE)
  add_test(NAME web_page_js_test
    COMMAND ${LIGHTBOX_NODE_EXECUTABLE} --test
            ${CMAKE_CURRENT_SOURCE_DIR}/page/pose.test.mjs
            ${CMAKE_CURRENT_SOURCE_DIR}/page/tf-editor.test.mjs)
  set_tests_properties(web_page_js_test PROPERTIES LABELS "web" TIMEOUT 60)
endif()

# The page itself in Debian's Chromium (playwright-core from tests/browser, which
# deploy/install-deps.sh installs with npm ci) against a WebServer with the recording backend:
# what the page sends and fetches. Fails where Chromium or playwright-core is missing.
add_executable(web_page_test_server PageTestServer.cpp)
target_link_libraries(web_page_test_server PRIVATE lightbox_web)
target_compile_definitions(web_page_test_server PRIVATE LIGHTBOX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(LIGHTBOX_NODE_EXECUTABLE)
  add_test(NAME web_page_browser_test
    COMMAND ${LIGHTBOX_NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/page/page.browser.test.mjs)
  set_tests_properties(web_page_browser_test PROPERTIES LABELS "web" TIMEOUT 240
    ENVIRONMENT "LIGHTBOX_PAGE_SERVER=$<TARGET_FILE:web_page_test_server>;LIGHTBOX_SOURCE_DIR=${CMAKE_SOURCE_DIR};PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1")
endif()

# lightbox-server's page listens on the cluster file's address (or --web-host) only.
if(TARGET lightbox-server AND TARGET lightbox-ingest)
  lightbox_add_gtest(web_listen_test SOURCES WebListenTest.cpp
    LIBS OpenSSL::SSL OpenSSL::Crypto nlohmann_json::nlohmann_json LABELS web TIMEOUT 120)
  target_compile_definitions(web_listen_test PRIVATE LIGHTBOX_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    LIGHTBOX_SERVER_BINARY="$<TARGET_FILE:lightbox-server>")
  add_dependencies(web_listen_test lightbox-server lightbox-ingest)
endif()
