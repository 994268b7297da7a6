/// @brief The text header of a NRRD file: fields, key/value pairs and the grid they describe.
#pragma once

#include "GridAffine.h"

#include <filesystem>
#include <map>
#include <string>

namespace lightbox::volume {

/// VTK's vtkNrrdReader decodes the samples but ignores "space", "space directions" and the
/// key/value pairs; this reads them (the header only, never the data).
struct NrrdHeader {
    std::map<std::string, std::string> fields;     // "space directions" -> "(..) (..) (..)"
    std::map<std::string, std::string> keyValues;  // "Segment0_Name" -> "liver"

    static NrrdHeader read(const std::filesystem::path& path);
    /// The voxel-to-LPS geometry for the given dims (RAS/LAS spaces converted to LPS).
    VolumeGeometry geometry(const brick::Index3& dims, const std::filesystem::path& path) const;
};

}  // namespace lightbox::volume
