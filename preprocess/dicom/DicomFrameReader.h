/// @brief Decodes single frames of DICOM files into stored values, one file open at a time.
#pragma once

#include "dicom/DicomCodecs.h"
#include "dicom/DicomFileScanner.h"

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <vector>

class DcmFileFormat;
class DcmFileCache;

namespace lightbox::dicom {

/// Keeps the most recently used file parsed (frames of a multi-frame file and tiles of a
/// mosaic come from it) and the most recently decoded frame.
class DicomFrameReader {
public:
    DicomFrameReader();
    ~DicomFrameReader();
    DicomFrameReader(const DicomFrameReader&) = delete;
    DicomFrameReader& operator=(const DicomFrameReader&) = delete;

    /// Stored values of one frame (rows x columns, row-major), with BitsStored masking and
    /// sign extension from HighBit applied. Throws volume::InputError naming the file.
    const std::vector<double>& readFrame(const DicomImageFile& file, std::uint32_t frame);

private:
    void open(const DicomImageFile& file);
    std::vector<std::uint8_t> jpeg2000Fragments(const DicomImageFile& file, std::uint32_t frame);

    std::filesystem::path openPath_;
    std::unique_ptr<FileBeneathRoot> file_;  // before format_: it outlives what reads from it
    std::unique_ptr<DcmFileFormat> format_;
    std::unique_ptr<DcmFileCache> cache_;
    std::filesystem::path framePath_;
    std::int64_t frameIndex_ = -1;
    std::vector<double> frame_;
    std::vector<std::uint8_t> raw_;
    /// First fragment of each frame of the open file, learnt as frames decode: DCMTK cannot
    /// find it on its own when the offset table is empty and frames span fragments.
    std::map<std::uint32_t, std::uint32_t> fragmentStart_;
};

}  // namespace lightbox::dicom
