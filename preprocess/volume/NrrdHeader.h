/// @brief The text header of a NRRD file: fields, key/value pairs and the grid they describe.
#pragma once

#include "GridAffine.h"

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

namespace lightbox::volume {

/// The header only, never the data: fields, key/value pairs, and where the data starts.
struct NrrdHeader {
    std::map<std::string, std::string> fields;     // "space directions" -> "(..) (..) (..)"
    std::map<std::string, std::string> keyValues;  // "Segment0_Name" -> "liver"
    std::uint64_t dataOffset = 0;                  // first byte after the blank line

    static NrrdHeader read(const std::filesystem::path& path);
    /// The voxel-to-LPS geometry for the given dims (RAS/LAS/RPS spaces converted to LPS).
    VolumeGeometry geometry(const brick::Index3& dims, const std::filesystem::path& path) const;
};

/// Opens a NRRD (.nrrd, or .nhdr with one detached data file) with raw or gzip encoding as a
/// streaming source. VTK 9.1's vtkNrrdReader is not used for NRRD: it takes any first axis
/// of 9 samples or fewer for vector components, flips rows in LAS space, ignores space
/// directions and holds the whole image in memory.
std::unique_ptr<VolumeSource> openNrrdVolume(const std::filesystem::path& path);

}  // namespace lightbox::volume
