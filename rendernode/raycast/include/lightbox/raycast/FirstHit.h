/// @brief Where a ray first reaches a threshold of the trilinear field, found exactly: a walk
/// over the trilinear cells (voxel centres at their corners) that skips every cell whose
/// corners all lie below the threshold (the void volume of Neubauer et al. 2004, section
/// 4.2.1) and solves the cubic the field is along the ray inside each other cell.
#pragma once

#include "lightbox/raycast/DenseVolume.h"
#include "lightbox/raycast/Ray.h"

#include <array>
#include <optional>

namespace lightbox::raycast {

/// Along a ray inside one cell the trilinear field is a cubic in the distance s from the
/// cell's entry: c[0] + c[1] s + c[2] s^2 + c[3] s^3.
using CellCubic = std::array<double, 4>;
double evaluateCubic(const CellCubic& c, double s);

/// The first s in [0, length] where the cubic reaches `level` (cubic(s) >= level), or empty:
/// [0, length] is cut at the cubic's extrema into monotone pieces and the first piece that
/// ends at or above level is bisected to double precision. A piece whose ends both lie below
/// level holds no crossing (it is monotone), so no crossing is missed however thin.
std::optional<double> firstCubicCrossing(const CellCubic& c, double length, double level);

/// The first t in [t0, t1] where sampleTrilinear(v, ov + dv t) >= threshold, exact to double
/// precision inside each cell (not a step's sample): ov, dv map the ray parameter to voxel
/// coordinates. The entry point counts: a ray that starts at or above the threshold hits at
/// t0. The walk visits at most every cell the segment crosses once; the clamp-to-edge half
/// cells at the volume's faces are cells too, so the field is the one sampleTrilinear gives.
/// Returns empty when nothing is hit or the interval is empty.
std::optional<double> firstHit(const DenseVolume& v, Vec3 ov, Vec3 dv, double t0, double t1,
                               double threshold);

/// The same walk over any field on the grid of `dims`: the first t where the field reaches
/// `level` from above (field <= level) when `below`, else from below (field >= level). Cells
/// whose corners all lie on the far side are skipped. A signed distance field's surface at
/// level 0 is `below` (negative inside).
std::optional<double> firstHit(const brick::Index3& dims, const float* field, bool below,
                               Vec3 ov, Vec3 dv, double t0, double t1, double level);

}  // namespace lightbox::raycast
