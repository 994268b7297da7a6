/// @brief Depth-dependent resolution rules of Agus et al. 2008 (eq. 3, 5) and pinhole footprints.
#include "lightbox/raycast/LevelOfDetail.h"

#include "lightbox/raycast/EndoscopeCamera.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lightbox::raycast {

double lightFieldVoxelSizeMm(const display::LightFieldDisplay& d, double z) {
    return d.pixelSizeMm +
           2.0 * std::abs(z) * std::tan(0.5 * d.beamAngleDeg * std::numbers::pi / 180.0);
}

double pinholeFootprintMm(const display::Camera& c, int heightPx, double distance) {
    if (c.type == display::CameraType::Orthographic) return c.heightMm / heightPx;
    return 2.0 * distance * std::tan(0.5 * c.fovYDeg * std::numbers::pi / 180.0) / heightPx;
}

double displayResolutionMm(const display::DisplayModel& d, const display::Camera* sceneCamera,
                           const display::Vec3& p) {
    using display::DisplayKind;
    auto pinhole = [&](const display::Camera& c, int heightPx) {
        const display::Vec3 forward = display::normalize(c.lookAt - c.eye);
        return pinholeFootprintMm(c, heightPx, std::max(0.0, display::dot(p - c.eye, forward)));
    };
    auto perspective = [&](double atScreen, double distance) {
        return atScreen * std::max(0.0, distance - p.z) / distance;
    };
    switch (d.kind) {
    case DisplayKind::LightField: return lightFieldVoxelSizeMm(d.lightField, p.z);
    case DisplayKind::Mono: {
        const display::Camera* c = d.mono.camera ? &*d.mono.camera : sceneCamera;
        if (!c) throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        return pinhole(*c, d.mono.height);
    }
    case DisplayKind::Stereo:
        if (!sceneCamera)
            throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        return pinhole(*sceneCamera, d.stereo.height);
    case DisplayKind::Lenticular:
        return perspective(d.lenticular.lensPitchMm, d.lenticular.viewingDistanceMm);
    case DisplayKind::Quilt:
        return perspective(d.quilt.screenWidthMm / d.quilt.viewWidth, d.quilt.viewingDistanceMm);
    case DisplayKind::Endoscope: {
        if (!sceneCamera)
            throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        // The finest pixel anywhere in the lens, at p's distance from the tip.
        const EndoscopeLens lens =
            endoscopeLens(*sceneCamera, d.endoscope.width, d.endoscope.height);
        return endoscopeSmallestPixelAngle(lens) * length(p - lens.eye);
    }
    }
    return 0;
}

int lodLevel(double sMm, double v0Mm, int maxLevel, double bias) {
    const double l = std::floor(std::log2(sMm / v0Mm) + bias);
    if (!(l > 0)) return 0;  // also catches NaN from a non-positive size
    return static_cast<int>(std::min<double>(l, maxLevel));
}

}  // namespace lightbox::raycast
