# lightbox-server: brick service (bricks), coordinator, DVI composition (compose), output sinks
# (sinks) and the executable (app). Guarded so each module can land on main on its own.
foreach(dir bricks coordinator compose sinks input web app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt AND NOT dir IN_LIST LIGHTBOX_SKIP_MODULES)
    add_subdirectory(${dir})
  endif()
endforeach()
