# Readers (volume, dicom, labels, pacs) feed the octree builder; app is the CLI.
# The source interface every reader implements (header only).
add_library(lightbox_volume_api INTERFACE)
target_include_directories(lightbox_volume_api INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lightbox_volume_api INTERFACE lightbox_brick)

foreach(dir volume dicom labels pacs octree app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt AND NOT dir IN_LIST LIGHTBOX_SKIP_MODULES)
    add_subdirectory(${dir})
  endif()
endforeach()
