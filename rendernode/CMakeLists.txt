# The render node: gl (the only EGL/GL code), raycast (CPU maths and reference), and friends.
add_subdirectory(shaders)
add_subdirectory(gl)
# Guarded so that each module can land on main on its own.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/raycast/CMakeLists.txt)
  add_subdirectory(raycast)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/loader/CMakeLists.txt)
  add_subdirectory(loader)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/CMakeLists.txt)
  add_subdirectory(app)
endif()
