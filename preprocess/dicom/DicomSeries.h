/// @brief Public entry points: discover DICOM image series and open one as a streaming source.
#pragma once

#include "volume/VolumeSource.h"

#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lightbox::dicom {

/// One image volume found on disk. A DICOM series may hold several volumes (the same
/// SeriesInstanceUID with other SeriesNumbers, geometries or Siemens mosaics); each is
/// its own summary, told apart by volumeId.
struct SeriesSummary {
    std::string seriesUid;
    std::string modality;
    std::string description;  // SeriesDescription; never patient identity
    long seriesNumber = 0;
    brick::Index3 dims{0, 0, 0};  // columns, rows, slices (before spacing checks)
    std::size_t fileCount = 0;
    std::size_t frameCount = 0;  // frames over all files (a mosaic is one frame)
    bool mosaic = false;
    bool multiFrame = false;
    /// Unique within one scan: the UID, or "UID#n" when several volumes share the UID.
    std::string volumeId;
    std::vector<std::filesystem::path> files;
};

/// Recursively finds image series under a folder (or a single file). Non-DICOM files,
/// DICOMDIRs, non-image objects and colour images are skipped.
std::vector<SeriesSummary> scanDicomFolder(const std::filesystem::path& folderOrFile);

struct DicomOpenOptions {
    /// A volumeId or a SeriesInstanceUID (then the largest volume with that UID).
    std::optional<std::string> seriesUid;
    /// Resample missing slices, non-uniform spacing and gantry tilt onto a uniform
    /// orthogonal grid (float32 real values) instead of refusing them.
    bool resample = false;
};

/// Opens one series (the given UID, or the largest volume by voxel count) as a streaming
/// source. Throws volume::InputError (one line) when nothing usable is there.
std::unique_ptr<volume::VolumeSource> openDicomSeries(const std::filesystem::path& folderOrFile,
                                                      const DicomOpenOptions& options);

}  // namespace lightbox::dicom
