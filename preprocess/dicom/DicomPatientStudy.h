/// @brief Patient and study identity of a DICOM series, for the server's access-controlled
/// sidecar: brick stores never carry it (they go to every render node).
#pragma once

#include <filesystem>
#include <string>

namespace lightbox::dicom {

struct PatientStudy {
    std::string patientName, patientId, birthDate, sex;
    std::string studyDate, studyDescription, accession, studyUid;
};

/// Reads the tags from one file of the series. Throws volume::InputError if it is unreadable.
/// With a root (the folder scanned), the file is opened beneath it like every series file.
PatientStudy readPatientStudy(const std::filesystem::path& file,
                              const std::filesystem::path& root = {});

}  // namespace lightbox::dicom
