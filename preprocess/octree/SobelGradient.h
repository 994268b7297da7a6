/// @brief 5x5x5 Sobel gradients of a brick, in physical units, and their 8-bit encoding.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"

#include <cstdint>
#include <span>
#include <vector>

namespace lightbox::octree {

/// Margin of input voxels the 5-tap filter needs on each side of an output voxel.
inline constexpr int kSobelRadius = 2;

/// Gradient of `in`, a cube of n + 4 voxels per side (x fastest), at its inner n^3 voxels.
/// The separable kernel is smoothing [1 4 6 4 1]/16 across and derivative [-1 -2 0 2 1]/8
/// along each axis, so a linear ramp gives its exact slope. Output is 3 floats per voxel:
/// d/di, d/dj, d/dk divided by the axis spacing (units per mm along the voxel axes).
void sobelGradient(std::span<const float> in, int n, const brick::Vec3d& spacing,
                   std::span<float> out);

/// The magnitude code w in 1..127 stands for 2^((w - kGradientLogZero) / kGradientStepsPerOctave)
/// real units per mm: a fixed log scale, so every voxel is encoded alike whatever its brick.
inline constexpr double kGradientLogZero = 64.0;
inline constexpr double kGradientStepsPerOctave = 4.0;

/// Packs gradients into snorm8x4: xyz = unit direction * 127, w = log-magnitude code (0: flat).
/// Returns the largest magnitude of the brick, kept in its node record for culling.
/// See protocol/brick/FORMAT.md for why.
float encodeGradients(std::span<const float> gradients, std::span<std::int8_t> packed);

double decodeGradientMagnitude(std::int8_t w);
/// Inverse of encodeGradients for one voxel, as the renderer decodes it.
brick::Vec3d decodeGradient(const std::int8_t* packed);

}  // namespace lightbox::octree
