/// @brief Voxel-to-LPS affines and the geometry they describe.
#include "GridAffine.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace lightbox::volume {

VolumeGeometry geometryFromAffine(const GridAffine& a, const brick::Index3& dims,
                                  const std::string& what) {
    VolumeGeometry g;
    g.dims = dims;
    g.origin = a.translation;
    for (int c = 0; c < 3; ++c) {
        double n2 = 0;
        for (int r = 0; r < 3; ++r) n2 += a.linear[r * 3 + c] * a.linear[r * 3 + c];
        const double n = std::sqrt(n2);
        if (!(n > 1e-12) || !std::isfinite(n))
            throw InputError(what + ": voxel axis " + std::to_string(c) +
                             " of the affine has zero or invalid length");
        g.spacing[c] = n;
        for (int r = 0; r < 3; ++r) g.direction[r * 3 + c] = a.linear[r * 3 + c] / n;
    }
    const auto& d = g.direction;
    const double det = d[0] * (d[4] * d[8] - d[5] * d[7]) - d[1] * (d[3] * d[8] - d[5] * d[6]) +
                       d[2] * (d[3] * d[7] - d[4] * d[6]);
    if (std::abs(det) < 1e-6)
        throw InputError(what + ": the voxel axes of the affine are degenerate (coplanar)");
    for (double v : g.origin)
        if (!std::isfinite(v)) throw InputError(what + ": the origin is not finite");
    return g;
}

double maxAxisSkew(const VolumeGeometry& g) {
    double worst = 0;
    for (int a = 0; a < 3; ++a)
        for (int b = a + 1; b < 3; ++b) {
            double dot = 0;
            for (int r = 0; r < 3; ++r) dot += g.direction[r * 3 + a] * g.direction[r * 3 + b];
            worst = std::max(worst, std::abs(dot));
        }
    return worst;
}

bool sameGrid(const VolumeGeometry& a, const VolumeGeometry& b, double tolMm) {
    if (a.dims != b.dims) return false;
    for (int corner = 0; corner < 8; ++corner) {
        brick::Vec3d ijk{};
        for (int ax = 0; ax < 3; ++ax) ijk[ax] = (corner >> ax & 1) ? double(a.dims[ax] - 1) : 0.0;
        const auto pa = a.voxelToPatient(ijk);
        const auto pb = b.voxelToPatient(ijk);
        double d2 = 0;
        for (int r = 0; r < 3; ++r) d2 += (pa[r] - pb[r]) * (pa[r] - pb[r]);
        if (std::sqrt(d2) > tolMm) return false;
    }
    return true;
}

std::string describeGrid(const VolumeGeometry& g) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%lldx%lldx%lld spacing %.4g,%.4g,%.4g origin %.4g,%.4g,%.4g",
                  static_cast<long long>(g.dims[0]), static_cast<long long>(g.dims[1]),
                  static_cast<long long>(g.dims[2]), g.spacing[0], g.spacing[1], g.spacing[2],
                  g.origin[0], g.origin[1], g.origin[2]);
    return buf;
}

}  // namespace lightbox::volume
