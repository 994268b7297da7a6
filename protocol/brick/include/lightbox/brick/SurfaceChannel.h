/// @brief The surface channel: per label, a quantised signed distance to its smoothed surface.
#pragma once

#include "lightbox/brick/BrickFormat.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace lightbox::brick {

/// Distances are clamped to +-kSurfaceBandVoxels voxels of the brick's level (the narrow band).
inline constexpr float kSurfaceBandVoxels = 4.0f;
/// A stored int8 q decodes to q * kSurfaceBandVoxels / 127 voxels of its level, as an
/// R8_SNORM texel t decodes to t * kSurfaceBandVoxels.
inline constexpr int kSurfaceQuantSteps = 127;
/// Labels with samples in one brick, at most (the builder refuses more, in one line): it bounds
/// a blob to kMaxSurfaceBlobBytes, which the transport's messages must carry.
inline constexpr std::size_t kMaxSurfaceLabelsPerBrick = 256;
inline constexpr const char* kSurfaceEncoding =
    "int8 per label per sample: distance = q*4/127 voxels of the level, negative inside";

inline std::int8_t quantiseSurfaceDistance(float voxels) {
    const float q = std::round(voxels * (kSurfaceQuantSteps / kSurfaceBandVoxels));
    return static_cast<std::int8_t>(std::fmax(-kSurfaceQuantSteps, std::fmin(kSurfaceQuantSteps, q)));
}
inline float surfaceDistance(std::int8_t q) {
    return static_cast<float>(q) * (kSurfaceBandVoxels / kSurfaceQuantSteps);
}

/// Bytes before the first plane of a blob with `labels` planes: a u16 count, the u16 ids,
/// zero padding to a multiple of 8.
constexpr std::size_t surfaceBlobHeaderSize(std::size_t labels) { return (2 + 2 * labels + 7) / 8 * 8; }

/// The largest surface blob: 256 planes of a 64^3 brick with its apron, and the ids.
inline constexpr std::size_t kMaxSurfaceBlobBytes =
    surfaceBlobHeaderSize(kMaxSurfaceLabelsPerBrick) + kMaxSurfaceLabelsPerBrick * 66 * 66 * 66;

/// A decoded surface blob, viewed in place: the ids (ascending) and one plane of
/// `voxels` = (B+2)^3 samples per id, x fastest, in the id's order.
struct SurfaceBlobView {
    std::vector<std::uint16_t> labels;
    std::span<const std::int8_t> planes;
    std::size_t voxels = 0;
    /// The plane of label `id`, or empty when this brick holds none of it (wholly outside).
    std::span<const std::int8_t> plane(std::uint32_t id) const;
};

/// Checks and views raw (decoded) surface bytes of a brick of `voxels` samples. The view
/// points into `raw`. Throws StoreError on a malformed layout.
SurfaceBlobView viewSurfaceBlob(std::span<const std::byte> raw, std::size_t voxels);

/// Lays out the raw bytes of a surface blob from ascending ids and their planes (concatenated).
std::vector<std::byte> packSurfaceBlob(std::span<const std::uint16_t> labels,
                                       std::span<const std::int8_t> planes, std::size_t voxels);

/// The plane count a raw size implies for bricks of `voxels` samples; throws StoreError
/// where no count fits.
std::size_t surfaceLabelCountForSize(std::uint64_t rawSize, std::size_t voxels);

}  // namespace lightbox::brick
