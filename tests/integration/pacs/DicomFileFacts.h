/// @brief Independent expectations for PACS tests: what DCMTK reads from the files themselves.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace lightbox::test {

/// Header facts of one DICOM file (pixel data not loaded).
struct DicomFileFacts {
    std::string studyUid, seriesUid, sopInstanceUid, sopClassUid, transferSyntaxUid;
    std::string patientId, studyDate, modality;
};

DicomFileFacts readFacts(const std::filesystem::path& file);

/// PixelData exactly as stored: the native bytes, or for an encapsulated transfer syntax
/// every item (offset table and fragments) concatenated.
std::vector<std::uint8_t> pixelDataBytes(const std::filesystem::path& file);

/// Facts of every DICOM Part 10 file under dir, keyed by SOP Instance UID.
std::map<std::string, std::pair<std::filesystem::path, DicomFileFacts>> factsByInstance(
    const std::filesystem::path& dir);

}  // namespace lightbox::test
