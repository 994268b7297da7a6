# Research-format readers: raw (+ vtk.js, Open SciVis), VTK (NIfTI, NRRD, MetaImage), OpenVDB.
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel CommonExecutionModel IOImage)
find_package(ZLIB REQUIRED)
# Debian's FindOpenVDB.cmake insists on Boost CMake configs that libopenvdb-dev does not pull
# in; the shared library carries its own dependencies, so find it directly.
if(NOT TARGET lightbox::openvdb)
  find_path(LIGHTBOX_OPENVDB_INCLUDE openvdb/openvdb.h REQUIRED)
  find_library(LIGHTBOX_OPENVDB_LIB openvdb REQUIRED)
  find_package(TBB REQUIRED)
  find_package(Imath REQUIRED)
  add_library(lightbox::openvdb INTERFACE IMPORTED GLOBAL)
  target_include_directories(lightbox::openvdb INTERFACE ${LIGHTBOX_OPENVDB_INCLUDE})
  target_link_libraries(lightbox::openvdb INTERFACE ${LIGHTBOX_OPENVDB_LIB} TBB::tbb Imath::Imath)
endif()

add_library(lightbox_volume STATIC
  GridAffine.cpp
  NrrdHeader.cpp
  RawVolumeFiles.cpp
  RawVolumeSource.cpp
  StoredType.cpp
  VdbVolumeSource.cpp
  VolumeFiles.cpp
  VtkVolumeSource.cpp
)
target_link_libraries(lightbox_volume
  PUBLIC lightbox_volume_api ${VTK_LIBRARIES}
  PRIVATE lightbox::openvdb nlohmann_json::nlohmann_json spdlog::spdlog ZLIB::ZLIB)
set_target_properties(lightbox_volume PROPERTIES POSITION_INDEPENDENT_CODE ON)
