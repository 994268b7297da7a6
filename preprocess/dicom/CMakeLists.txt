# DICOM series discovery and streaming decode (DCMTK + OpenJPEG for JPEG 2000).
find_package(DCMTK REQUIRED CONFIG)
find_package(OpenJPEG REQUIRED CONFIG)

add_library(lightbox_dicom STATIC
  DicomCodecs.cpp
  Jpeg2000Decoder.cpp
  SiemensCsaHeader.cpp
  DicomFileScanner.cpp
  DicomFrameReader.cpp
  DicomSeriesSource.cpp
  DicomSeries.cpp
  DicomPatientStudy.cpp)
target_include_directories(lightbox_dicom PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(lightbox_dicom
  PUBLIC lightbox_volume_api
  PRIVATE DCMTK::dcmdata DCMTK::dcmjpeg DCMTK::dcmjpls DCMTK::oflog DCMTK::ofstd openjp2
          spdlog::spdlog Threads::Threads)
