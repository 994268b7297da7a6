/// @brief Depth-dependent resolution rules of seed 003 (eq. 3, 5) and pinhole footprints.
#include "lightbox/raycast/LevelOfDetail.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lightbox::raycast {

double lightFieldVoxelSizeMm(const display::LightFieldDisplay& d, double z) {
    return d.pixelSizeMm +
           2.0 * std::abs(z) * std::tan(0.5 * d.beamAngleDeg * std::numbers::pi / 180.0);
}

double pinholeFootprintMm(const display::Camera& c, int heightPx, double distance) {
    if (c.type == display::CameraType::Orthographic) return c.heightMm / heightPx;
    return 2.0 * distance * std::tan(0.5 * c.fovYDeg * std::numbers::pi / 180.0) / heightPx;
}

int lodLevel(double sMm, double v0Mm, int maxLevel, double bias) {
    const double l = std::floor(std::log2(sMm / v0Mm) + bias);
    if (!(l > 0)) return 0;  // also catches NaN from a non-positive size
    return static_cast<int>(std::min<double>(l, maxLevel));
}

}  // namespace lightbox::raycast
