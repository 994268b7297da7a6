# Label maps: NRRD/NIfTI label volumes (through lightbox_volume) and DICOM-SEG (DCMTK dcmseg);
# their smoothed surfaces as level sets (OpenVDB).
find_package(DCMTK REQUIRED CONFIG)

add_library(lightbox_labels STATIC
  LabelTableFiles.cpp
  SegLabelSource.cpp
  VolumeLabelSource.cpp
  LabelSurfaces.cpp
)
target_link_libraries(lightbox_labels
  PUBLIC lightbox_volume lightbox_volume_api lightbox_octree
  PRIVATE lightbox::openvdb DCMTK::dcmseg DCMTK::dcmfg DCMTK::dcmiod DCMTK::dcmdata nlohmann_json::nlohmann_json)
set_target_properties(lightbox_labels PROPERTIES POSITION_INDEPENDENT_CODE ON)
