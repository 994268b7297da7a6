# The brick-store format: pure CPU, linked by preprocess, server and nodes.
add_library(lightbox_brick
  src/VolumeGeometry.cpp
  src/BrickFormat.cpp
  src/BlobCodec.cpp
  src/StoreMetadata.cpp
  src/BrickStoreWriter.cpp
  src/BrickStoreReader.cpp
  src/StoreVerifier.cpp
  src/AtomicFile.cpp
  src/SurfaceChannel.cpp
)
target_include_directories(lightbox_brick PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_brick
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::ZSTD PkgConfig::XXHASH Threads::Threads)
