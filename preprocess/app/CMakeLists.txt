# lightbox-ingest: the command line over the readers and the octree builder.
add_executable(lightbox-ingest main.cpp IngestProgress.cpp NiftiExport.cpp)
target_include_directories(lightbox-ingest PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_definitions(lightbox-ingest PRIVATE LIGHTBOX_VERSION="${PROJECT_VERSION}")
target_link_libraries(lightbox-ingest PRIVATE
  lightbox_octree lightbox_dicom lightbox_volume lightbox_labels lightbox_pacs
  CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
