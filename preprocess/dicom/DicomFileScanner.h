/// @brief Reads DICOM headers (no pixels) and groups image frames into candidate volumes.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace lightbox::dicom {

using brick::Vec3d;

/// How one frame's stored samples are laid out and encoded.
struct PixelFormat {
    std::uint32_t rows = 0;
    std::uint32_t columns = 0;
    std::uint32_t bitsAllocated = 0;
    std::uint32_t bitsStored = 0;
    std::uint32_t highBit = 0;
    bool isSigned = false;
    std::string transferSyntax;  // UID
};

/// Geometry and value transform of one frame, from the top level or functional groups.
struct FrameRecord {
    std::uint32_t frame = 0;
    std::optional<Vec3d> position;
    std::optional<std::array<double, 6>> orientation;   // row cosines, then column cosines
    std::optional<std::array<double, 2>> pixelSpacing;  // DICOM order: between rows, columns
    double slope = 1.0;
    double intercept = 0.0;
};

/// Everything the reader needs from one image file, without its pixel data.
struct DicomImageFile {
    std::filesystem::path path;
    /// The folder scanned (empty for a single file): every later read of `path` stays beneath
    /// it (FileBeneathRoot).
    std::filesystem::path root;
    std::string seriesUid;
    std::string modality;
    std::string description;
    long seriesNumber = 0;
    long instanceNumber = 0;
    /// EchoNumbers and TemporalPositionIdentifier: several volumes at the same positions
    /// in one series (multi-echo, dynamic) are told apart by these.
    std::string echo;
    std::string temporalPosition;
    PixelFormat pixel;
    std::uint32_t numberOfFrames = 1;
    bool enhanced = false;
    double spacingBetweenSlices = 0.0;
    double sliceThickness = 0.0;
    std::optional<double> pixelPadding;  // stored value
    // Siemens MOSAIC: the tile grid and the CSA slice normal.
    std::uint32_t mosaicImages = 0;
    std::uint32_t tileRows = 0;
    std::uint32_t tileColumns = 0;
    std::optional<Vec3d> mosaicNormal;
    std::vector<FrameRecord> frames;
};

/// Reads one file's header. Returns nullopt with a one-line skipReason when the file is
/// not a DICOM greyscale image this reader handles.
/// With a root, the file is opened beneath it (a link leading out throws volume::InputError).
std::optional<DicomImageFile> readImageHeader(const std::filesystem::path& path,
                                              std::string& skipReason,
                                              const std::filesystem::path& root = {});

/// One volume candidate: frames that share series, number, matrix and orientation.
struct VolumeGroup {
    std::string volumeId;
    std::vector<std::pair<std::size_t, std::size_t>> frames;  // (file index, frame index)
    std::size_t fileCount = 0;
};

struct ScanResult {
    std::vector<DicomImageFile> files;
    std::vector<VolumeGroup> groups;
    std::vector<std::pair<std::filesystem::path, std::string>> skipped;
};

/// Recursively reads every regular file under folderOrFile (or that file) and groups them.
/// Links to folders are not descended into; a link to a file is read only when it resolves
/// inside the folder (a link leading out of it throws volume::InputError, one line, naming it).
ScanResult scanFiles(const std::filesystem::path& folderOrFile);

/// Slices a group contributes: its frame count, or the mosaic tile count.
std::int64_t groupSliceCount(const ScanResult& scan, const VolumeGroup& group);

}  // namespace lightbox::dicom
