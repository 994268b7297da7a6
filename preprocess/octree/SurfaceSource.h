/// @brief Per-label signed distance fields that the builder samples into the surface channel.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lightbox::octree {

/// One smoothed surface per label and octree level, as signed distances (FORMAT.md, surface
/// channel). Implemented over OpenVDB level sets in preprocess/labels.
class SurfaceSource {
public:
    virtual ~SurfaceSource() = default;
    /// The ids that kept a surface, ascending.
    virtual const std::vector<std::uint16_t>& labels() const = 0;
    /// The radius (level-0 voxels) of the morphological opening the surfaces went through.
    virtual double openingRadiusVoxels() const = 0;
    /// Fills out[n^3] (x fastest) with the quantised distance (quantiseSurfaceDistance) of label
    /// labels()[index] at the level-`level` voxels first + (i, j, k), which may lie outside the
    /// volume. Returns false, leaving out unspecified, where every sample is outside the band.
    /// Called from many threads at once.
    virtual bool sampleBrick(std::size_t index, int level, const brick::Index3& first, int n,
                             std::int8_t* out) const = 0;
};

}  // namespace lightbox::octree
