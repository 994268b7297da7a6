if(NOT TARGET lightbox_web)
  return()
endif()
find_package(OpenSSL REQUIRED)
lightbox_add_gtest(web_accounts_test SOURCES AccountStoreTest.cpp SessionStoreTest.cpp
  LIBS lightbox_web PkgConfig::SODIUM LABELS web TIMEOUT 120)
lightbox_add_gtest(web_server_test SOURCES WebServerTest.cpp
  LIBS lightbox_web PkgConfig::HTTPLIB OpenSSL::SSL OpenSSL::Crypto spdlog::spdlog
  LABELS web TIMEOUT 300)
target_compile_definitions(web_server_test PRIVATE LIGHTBOX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
