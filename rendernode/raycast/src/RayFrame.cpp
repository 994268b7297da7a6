/// @brief Affine ray frames derived from the same camera and MCOP models as RayGeneration.cpp.
#include "lightbox/raycast/RayFrame.h"

#include "lightbox/raycast/RayGeneration.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lightbox::raycast {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Pinhole: dir = F + R x + U y with x, y the scaled NDC of the pixel centre.
RayFrame pinholeFrame(const Camera& c, int w, int h) {
    const CameraBasis b = cameraBasis(c);
    const double th = std::tan(0.5 * c.fovYDeg * kDegToRad);
    const double aspect = double(w) / h;
    RayFrame f;
    f.o0 = c.eye;
    f.d0 = b.forward - b.right * (th * aspect) + b.up * th;
    f.dx = b.right * (2.0 * th * aspect / w);
    f.dy = b.up * (-2.0 * th / h);
    return f;
}

RayFrame orthographicFrame(const Camera& c, int w, int h) {
    const CameraBasis b = cameraBasis(c);
    const double half = 0.5 * c.heightMm;
    const double aspect = double(w) / h;
    RayFrame f;
    f.o0 = c.eye - b.right * (half * aspect) + b.up * half;
    f.ox = b.right * (2.0 * half * aspect / w);
    f.oy = b.up * (-2.0 * half / h);
    f.d0 = b.forward;
    return f;
}

RayFrame cameraFrame(const Camera& c, int w, int h) {
    if (c.type == display::CameraType::Endoscope)
        throw std::invalid_argument("an endoscope camera's rays have no affine frame");
    return c.type == display::CameraType::Pinhole ? pinholeFrame(c, w, h)
                                                  : orthographicFrame(c, w, h);
}

// The centre pinhole direction has unit forward component, so its focal-plane point is
// eye + focal * dir: the eye's direction to it stays affine in the pixel.
RayFrame stereoFrame(const Camera& c, double separation, int eye, int w, int h) {
    const CameraBasis b = cameraBasis(c);
    const double side = eye == 0 ? -0.5 : 0.5;
    RayFrame f = cameraFrame(c, w, h);
    const Vec3 shift = b.right * (side * separation);
    f.o0 = f.o0 + shift;
    if (c.type == display::CameraType::Pinhole) {
        const double focal = length(c.lookAt - c.eye);
        f.d0 = f.d0 * focal - shift;
        f.dx = f.dx * focal;
        f.dy = f.dy * focal;
    }
    return f;
}

// Agus et al. 2008 eq. 4: S is affine in the pixel, and so is [(Sx-Ex)/Ez, (Sy-Vy)/Vz, -1].
RayFrame projectorFrame(const display::LightFieldDisplay& d, int p) {
    const display::Projector& pr = d.projectors.at(std::size_t(p));
    const Vec3 e = pr.emitter;
    RayFrame f;
    f.o0 = {e.x + pr.imageMinX, e.y + pr.imageMaxY, 0};
    f.ox = {(pr.imageMaxX - pr.imageMinX) / d.projectorWidth, 0, 0};
    f.oy = {0, -(pr.imageMaxY - pr.imageMinY) / d.projectorHeight, 0};
    f.d0 = {(f.o0.x - e.x) / e.z, (f.o0.y - d.viewerHeightMm) / d.viewerDistanceMm, -1};
    f.dx = {f.ox.x / e.z, 0, 0};
    f.dy = {0, f.oy.y / d.viewerDistanceMm, 0};
    f.tMin = -kInfinity;
    return f;
}

RayFrame quiltFrame(const display::QuiltDisplay& d, int view) {
    const double cone = d.viewConeDeg * kDegToRad;
    const double angle = -0.5 * cone + cone * view / (d.views - 1);
    const Vec3 cam{d.viewingDistanceMm * std::tan(angle), 0, d.viewingDistanceMm};
    RayFrame f;
    f.o0 = cam;
    f.d0 = Vec3{-0.5 * d.screenWidthMm, 0.5 * d.screenHeightMm, 0} - cam;
    f.dx = {d.screenWidthMm / d.viewWidth, 0, 0};
    f.dy = {0, -d.screenHeightMm / d.viewHeight, 0};
    return f;
}

}  // namespace

Ray RayFrame::ray(double px, double py) const {
    const double u = px + 0.5, v = py + 0.5;
    return {o0 + ox * u + oy * v, normalize(d0 + dx * u + dy * v), tMin, kInfinity};
}

RayFrame rayFrame(const display::DisplayModel& d, const display::Camera* sceneCamera, int image) {
    using display::DisplayKind;
    switch (d.kind) {
    case DisplayKind::Mono: {
        const Camera* c = d.mono.camera ? &*d.mono.camera : sceneCamera;
        if (!c) throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        return cameraFrame(*c, d.mono.width, d.mono.height);
    }
    case DisplayKind::Stereo:
        if (!sceneCamera)
            throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        return stereoFrame(*sceneCamera, d.stereo.eyeSeparationMm, image, d.stereo.width,
                           d.stereo.height);
    case DisplayKind::LightField: return projectorFrame(d.lightField, image);
    case DisplayKind::Quilt: return quiltFrame(d.quilt, image);
    case DisplayKind::Lenticular:
        throw std::invalid_argument("display '" + d.name +
                                    "': lenticular rays have no affine frame");
    case DisplayKind::Endoscope: break;
    }
    throw std::invalid_argument("display '" + d.name + "': endoscope rays have no affine frame");
}

}  // namespace lightbox::raycast
