add_subdirectory(brick)
add_subdirectory(display)
# cluster: the plain C++ contract; proto + grpc: its gRPC transport; dvi: the DVI frame format.
foreach(dir cluster proto grpc dvi)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt AND NOT dir IN_LIST LIGHTBOX_SKIP_MODULES)
    add_subdirectory(${dir})
  endif()
endforeach()
