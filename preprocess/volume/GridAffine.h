/// @brief Voxel-to-LPS affines and the geometry they describe.
#pragma once

#include "volume/VolumeSource.h"

#include <array>
#include <string>

namespace lightbox::volume {

/// p = linear * ijk + translation, in LPS mm; the columns of linear are the scaled i, j, k axes.
struct GridAffine {
    std::array<double, 9> linear{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
    brick::Vec3d translation{0, 0, 0};
};

/// spacing = column norms, direction = the normalised columns (kept even when they are not
/// orthogonal, as for sheared NIfTI affines). Throws InputError naming `what` on a zero or
/// degenerate axis.
VolumeGeometry geometryFromAffine(const GridAffine& a, const brick::Index3& dims,
                                  const std::string& what);

/// Largest |cos| between two direction columns: 0 for an orthogonal grid.
double maxAxisSkew(const VolumeGeometry& g);

/// Whether two grids describe the same voxels: equal dims, and every corner voxel centre of
/// `a` within tolMm of that of `b`.
bool sameGrid(const VolumeGeometry& a, const VolumeGeometry& b, double tolMm);

std::string describeGrid(const VolumeGeometry& g);

}  // namespace lightbox::volume
