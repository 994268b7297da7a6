# Display and scene descriptions: pure C++, JSON only (no GL, no gRPC).
add_library(lightbox_display
  src/Vec3.cpp
  src/JsonReading.cpp
  src/DisplayModel.cpp
  src/Scene.cpp
  src/PresetDirectory.cpp
)
target_include_directories(lightbox_display PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_display PUBLIC nlohmann_json::nlohmann_json)
