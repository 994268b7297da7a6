/// @brief Smooth surfaces of labelled objects: per label an opened signed distance field (OpenVDB).
#pragma once

#include "octree/SurfaceSource.h"
#include "volume/VolumeSource.h"

#include <cstdint>
#include <memory>

namespace lightbox::labels {

/// The default opening radius in voxels: removes spurs, one- to three-voxel noise and
/// staircase corners of hand-drawn masks, keeps every part at least 4 voxels thick.
inline constexpr double kDefaultSurfaceOpeningVoxels = 2.0;

struct SurfaceBuildOptions {
    /// Radius n of the spherical opening (erosion, then dilation), in level-0 voxels; 0 keeps
    /// the mask's own surface. Parts thinner than 2n vanish.
    double openingRadiusVoxels = kDefaultSurfaceOpeningVoxels;
    int levelCount = 1;  ///< octree levels to build (the store's)
    /// Bound on the level sets' memory in bytes (0: none); exceeding it is an InputError.
    std::uint64_t memoryLimit = 0;
};

struct SurfaceBuildStats {
    std::uint64_t gridBytes = 0;      ///< the finished level sets, all labels and levels
    std::uint64_t peakGridBytes = 0;  ///< the largest moment while building
    int labelsSeen = 0, labelsKept = 0;
};

/// Reads `labels` once, slice by slice, into one sparse mask per id (OpenVDB; memory follows
/// the objects' surface area), then per id: the signed distance of the mask's surface (the
/// iso-surface of the mask at half way between an inside and an outside voxel centre), the
/// erosion by n (the level set at -n, rebuilt), the dilation by n (the level set at +n of the
/// eroded set, rebuilt): the surface keeps the distance n from the eroded mask (Neubauer et al.
/// 2004, section 4.2.3). Coarser levels take the mean of the 2x2x2 finer distances, rebuilt as
/// a distance field in their own voxels. Throws volume::InputError.
std::unique_ptr<octree::SurfaceSource> buildLabelSurfaces(volume::LabelSource& labels,
                                                          const SurfaceBuildOptions& options,
                                                          SurfaceBuildStats* stats = nullptr);

}  // namespace lightbox::labels
