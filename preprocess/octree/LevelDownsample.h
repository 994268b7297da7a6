/// @brief 2x reduction of one octree level into the next: mean for intensities, mode for labels.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"

#include <cstddef>
#include <cstdint>
#include <span>

namespace lightbox::octree {

/// Reduces slices z = 2k (a) and 2k+1 (b, or null past the end) of nx * ny voxels into one
/// slice of ceil(nx/2) * ceil(ny/2). Intensities: mean of the voxels that exist, rounded half
/// up for integer types. Both slices are in `type`.
/// Output rows [rowBegin, rowEnd) only (default: all), so that callers can split the work.
void downsampleScalarSlice(brick::ScalarType type, const std::byte* a, const std::byte* b,
                           std::int64_t nx, std::int64_t ny, std::byte* out,
                           std::int64_t rowBegin = 0, std::int64_t rowEnd = -1);

/// Labels: the most frequent id among the voxels that exist; ties go to the smallest id, so the
/// result is deterministic and always one of the children's labels.
void downsampleLabelSlice(const std::uint16_t* a, const std::uint16_t* b, std::int64_t nx,
                          std::int64_t ny, std::uint16_t* out);

/// The majority label of n values (n <= 8) under the same tie rule.
std::uint16_t majorityLabel(const std::uint16_t* values, int n);

}  // namespace lightbox::octree
