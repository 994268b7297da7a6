# DICOM reader tests: each compares against a peer (dcm2niix, the uncompressed file, DCMTK).
find_package(VTK REQUIRED COMPONENTS IOImage CommonCore CommonDataModel)
find_package(DCMTK REQUIRED CONFIG)
find_package(OpenJPEG REQUIRED CONFIG)

lightbox_add_gtest(dicom_reference_test
  SOURCES DicomReferenceTest.cpp
  LIBS lightbox_dicom VTK::IOImage VTK::CommonCore VTK::CommonDataModel
  LABELS dicom TIMEOUT 600)

lightbox_add_gtest(dicom_transfer_syntax_test
  SOURCES DicomTransferSyntaxTest.cpp
  LIBS lightbox_dicom DCMTK::dcmdata VTK::IOImage VTK::CommonCore VTK::CommonDataModel
  LABELS dicom TIMEOUT 300)

lightbox_add_gtest(dicom_geometry_test
  SOURCES DicomGeometryTest.cpp
  LIBS lightbox_dicom DCMTK::dcmdata
  LABELS dicom TIMEOUT 300)

lightbox_add_gtest(dicom_multiframe_test
  SOURCES DicomMultiFrameTest.cpp
  LIBS lightbox_dicom DCMTK::dcmdata openjp2
  LABELS dicom TIMEOUT 300)

lightbox_add_gtest(dicom_bad_input_test
  SOURCES DicomBadInputTest.cpp DicomSymlinkTest.cpp
  LIBS lightbox_dicom DCMTK::dcmdata
  LABELS dicom TIMEOUT 300)
