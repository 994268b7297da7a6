# lightbox-node: the standalone render command over the display, raycast and gl modules.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)

# Everything but main, so that the GPU renderer and tests can link it.
add_library(lightbox_node_app STATIC
  FrameWriter.cpp
  ImageSelection.cpp
  ReferenceImageRenderer.cpp
  GpuImageRenderer.cpp
  RendererFactory.cpp
  RenderCommand.cpp
  ClusterNode.cpp
  HugePages.cpp
  MprSections.cpp
)
# Headers are included as "app/...".
target_include_directories(lightbox_node_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_include_directories(lightbox_node_app SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(lightbox_node_app PRIVATE
  LIGHTBOX_SOURCE_PRESET_DIR="${PROJECT_SOURCE_DIR}/config/presets")
target_link_libraries(lightbox_node_app
  PUBLIC lightbox_gl lightbox_raycast lightbox_mpr lightbox_display lightbox_brick lightbox_cluster_api
         nlohmann_json::nlohmann_json
  PRIVATE ${OpenCV_LIBS} spdlog::spdlog)

add_executable(lightbox-node main.cpp)
target_compile_definitions(lightbox-node PRIVATE LIGHTBOX_VERSION="${PROJECT_VERSION}")
target_link_libraries(lightbox-node PRIVATE lightbox_node_app lightbox_grpc_transport CLI11::CLI11
                                            spdlog::spdlog)
