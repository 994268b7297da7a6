/// @brief What a display can resolve at a depth: Agus et al. 2008 eq. 3 and 5, and pinhole footprints.
#pragma once

#include "lightbox/display/DisplayModel.h"

namespace lightbox::raycast {

/// Eq. 3: the smallest voxel the light field reproduces at distance z (mm) from the screen,
/// s(z) = s0 + 2|z| tan(Phi/2).
double lightFieldVoxelSizeMm(const display::LightFieldDisplay& d, double z);

/// Footprint in mm of one pixel at distance `distance` along a pinhole camera's axis.
double pinholeFootprintMm(const display::Camera& c, int heightPx, double distance);

/// The smallest detail (mm) the display shows at world point p: eq. 3 at p.z for the light
/// field; one pixel's footprint at p's depth along the view axis for mono and stereo cameras;
/// for lenticular and quilt panels one view sample at the screen (a lens pitch, or screen width
/// / view width) scaled by the view cameras' perspective, (dis - p.z) / dis. The working-set
/// loader refines a node while its voxel is larger than this.
double displayResolutionMm(const display::DisplayModel& d, const display::Camera* sceneCamera,
                           const display::Vec3& p);

/// Eq. 5: the coarsest level whose voxel (v0 * 2^l) is no larger than s, plus bias,
/// clamped to [0, maxLevel].
int lodLevel(double sMm, double v0Mm, int maxLevel, double bias = 0);

}  // namespace lightbox::raycast
