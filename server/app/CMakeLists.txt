# lightbox-server: the executable over bricks, coordinator, compose, sinks, the gRPC transport
# and the control page (server/web).
add_library(lightbox_server_app STATIC ServerRun.cpp SceneDriver.cpp ServerControl.cpp IngestJobs.cpp
  SpaceMouseSteering.cpp)
target_include_directories(lightbox_server_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(lightbox_server_app
  PUBLIC lightbox_coordinator lightbox_bricks lightbox_compose lightbox_sinks lightbox_grpc_transport
         lightbox_web lightbox_input
  PRIVATE lightbox_brick nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads)
target_compile_definitions(lightbox_server_app PRIVATE
  LIGHTBOX_SOURCE_PRESET_DIR="${PROJECT_SOURCE_DIR}/config/presets"
  LIGHTBOX_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")

add_executable(lightbox-server main.cpp)
target_compile_definitions(lightbox-server PRIVATE LIGHTBOX_VERSION="${PROJECT_VERSION}")
target_link_libraries(lightbox-server PRIVATE lightbox_server_app CLI11::CLI11 spdlog::spdlog)
