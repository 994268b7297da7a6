/// @brief A volume that can be read slab by slab, whatever its file format.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::volume {

using brick::ScalarType;
using brick::VolumeGeometry;

/// What a source knows about its volume before any voxel is read.
struct VolumeInfo {
    VolumeGeometry geometry;
    ScalarType scalarType = ScalarType::Int16;
    /// real value = slope * stored + intercept (DICOM rescale, NIfTI scl_*).
    double rescaleSlope = 1.0;
    double rescaleIntercept = 0.0;
    std::string modality;        // "CT", "MR", ... or empty
    std::string units;           // "HU" for CT, else empty
    std::vector<std::string> seriesUids;
    std::string sourceFormat;    // "dicom", "nifti", "nrrd", "mha", "raw", "vdb"
    std::string description;     // series description; never patient identity
};

/// Thrown for input the user gave that cannot be ingested. what() is one line.
class InputError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A volume that streams z-slices in order. Implementations must allow any
/// [z0, z0 + count) range, so that memory stays bounded by the caller's slab.
class VolumeSource {
public:
    virtual ~VolumeSource() = default;
    virtual const VolumeInfo& info() const = 0;
    /// Writes slices [z0, z0 + count) to dst: x fastest, then y, then z, in
    /// info().scalarType and host byte order. Throws InputError on bad data.
    virtual void readSlices(std::int64_t z0, std::int64_t count, void* dst) = 0;
};

/// A label volume on the same grid as the scalar, with its label table.
struct LabelTableEntry {
    std::string name;
    std::array<std::uint8_t, 3> rgb{255, 255, 255};
};
using LabelTable = std::map<std::uint32_t, LabelTableEntry>;

class LabelSource {
public:
    virtual ~LabelSource() = default;
    virtual const VolumeGeometry& geometry() const = 0;
    virtual const LabelTable& labelTable() const = 0;
    /// Writes label ids of slices [z0, z0 + count), x fastest, as uint16.
    virtual void readSlices(std::int64_t z0, std::int64_t count, std::uint16_t* dst) = 0;
};

}  // namespace lightbox::volume
