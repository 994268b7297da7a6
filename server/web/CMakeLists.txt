# The control page's HTTPS server: Boost.Beast over OpenSSL, libsodium Argon2id
# accounts, sessions, audit log and the JSON API over ControlBackend. No gRPC, no GL.
if(NOT TARGET lightbox_display)
  return()  # protocol/display left out
endif()
find_package(Boost 1.74 REQUIRED)  # Beast and Asio, header-only
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)  # the tests' client
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET GLOBAL libsodium)
find_package(OpenSSL REQUIRED)
add_library(lightbox_web
  src/AccountStore.cpp
  src/SessionStore.cpp
  src/AuditLog.cpp
  src/HttpServer.cpp
  src/WebServer.cpp
)
target_include_directories(lightbox_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_web
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE lightbox_display lightbox_brick Boost::headers PkgConfig::SODIUM OpenSSL::SSL OpenSSL::Crypto
          spdlog::spdlog Threads::Threads)
# The page's static files are served from a folder: this one unless WebConfig::pageDir says
# otherwise (lightbox-server passes it).
target_compile_definitions(lightbox_web PUBLIC
  LIGHTBOX_WEB_PAGE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/page")
