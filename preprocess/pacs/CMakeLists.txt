# PACS retrieval: C-FIND, C-GET and C-MOVE through DCMTK's dcmnet into a folder of files.
find_package(DCMTK REQUIRED CONFIG)

add_library(lightbox_pacs STATIC
  PacsClient.cpp
  PacsScu.cpp
  MoveStorageScp.cpp
  InstanceSink.cpp
  StorageContexts.cpp)
target_include_directories(lightbox_pacs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(lightbox_pacs
  PRIVATE DCMTK::dcmnet DCMTK::dcmdata DCMTK::oflog DCMTK::ofstd spdlog::spdlog Threads::Threads)
