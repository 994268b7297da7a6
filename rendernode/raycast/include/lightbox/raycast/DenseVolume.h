/// @brief A whole level-0 volume in memory (real scalar values, optional labels), sampled
/// trilinearly or nearest-neighbour. The CPU reference renders from it, so it holds the
/// entire volume by design: use it for tests and reference images, not for large studies.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"
#include "lightbox/display/Vec3.h"

#include <array>
#include <cstdint>
#include <vector>

namespace lightbox::brick {
class BrickStoreReader;
}

namespace lightbox::raycast {

using display::Vec3;

struct DenseVolume {
    brick::VolumeGeometry geometry;
    std::vector<float> values;           ///< real values (slope * stored + intercept), x fastest
    std::vector<std::uint16_t> labels;   ///< empty, or one id per voxel
    /// Empty, or the store's gradient channel as stored (snorm8x4, FORMAT.md): x, y, z the
    /// unit direction * 127 along the voxel axes i, j, k (per mm), w the log magnitude.
    std::vector<std::array<std::int8_t, 4>> gradients;
    /// Background objects' surfaces: per label a signed distance field of its mask on the
    /// level-0 grid, mm, negative inside (the background volume of Neubauer et al. 2004,
    /// section 4.2.3). Empty unless loaded or built.
    struct LabelDistanceField {
        std::uint16_t label = 0;
        std::vector<float> distanceMm;  ///< x fastest, like values
    };
    std::vector<LabelDistanceField> labelDistances;

    float at(std::int64_t i, std::int64_t j, std::int64_t k) const;
    std::uint16_t labelAt(std::int64_t i, std::int64_t j, std::int64_t k) const;
};

/// Trilinear sample at voxel coordinates (voxel centres at integers), clamp-to-edge outside,
/// as a GL texture with CLAMP_TO_EDGE samples it.
double sampleTrilinear(const DenseVolume& v, Vec3 p);
/// The same trilinear, clamp-to-edge sample of any field on the grid of `dims` (x fastest).
double sampleTrilinear(const brick::Index3& dims, const float* field, Vec3 p);
/// Central differences of the trilinear field at +-0.5 voxel along i, j, k (per voxel).
Vec3 gradientVoxel(const DenseVolume& v, Vec3 p);
/// The stored gradient at p, filtered as an RGBA8_SNORM texture is: raw components (/127) and
/// the log magnitude interpolated trilinearly (clamp-to-edge) over the non-flat corners, then
/// decoded. Components are real units per mm along the voxel axes i, j, k; (0, 0, 0) without a
/// gradient channel or where every corner is flat.
Vec3 sampleStoredGradient(const DenseVolume& v, Vec3 p);
/// Label of the voxel whose cell holds p (nearest neighbour), 0 outside or without labels.
std::uint16_t sampleLabel(const DenseVolume& v, Vec3 p);

/// Decodes every level-0 brick's scalar channel (and label and gradient channels, when asked
/// and stored) into a dense volume of real values. Throws brick::StoreError on a corrupt
/// store.
/// `surfaceLabels` names the labels whose surface channel (FORMAT.md) to decode into
/// labelDistances: distances in level-0 voxels along the index axes times the smallest
/// spacing (mm on an isotropic grid), +4 voxels (the band) where a brick holds none of the
/// label. One full float grid per label, so name only the ones rendered. Throws
/// brick::StoreError when the store has no surface channel or no surface for a named label.
DenseVolume loadLevel0(const brick::BrickStoreReader& store, bool withLabels,
                       bool withGradients = false,
                       const std::vector<std::uint32_t>& surfaceLabels = {});

}  // namespace lightbox::raycast
