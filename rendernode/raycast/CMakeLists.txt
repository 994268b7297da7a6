# Ray models, box clipping, transfer functions and the CPU reference renderer: plain C++,
# no GL, EGL or gRPC (the GLSL caster in rendernode/gl mirrors this maths).
add_library(lightbox_raycast
  src/Ray.cpp
  src/RayGeneration.cpp
  src/RayFrame.cpp
  src/EndoscopeCamera.cpp
  src/FirstHit.cpp
  src/PixelCoherence.cpp
  src/LevelOfDetail.cpp
  src/TransferFunction.cpp
  src/DenseVolume.cpp
  src/ReferenceRenderer.cpp
  src/ImageMapping.cpp
  src/CasterParams.cpp
  src/PassComposition.cpp
)
target_include_directories(lightbox_raycast PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lightbox_raycast PUBLIC lightbox_display lightbox_brick lightbox_shader_layouts
                      PRIVATE Threads::Threads)
