/// @brief Per-display ray models; each function is a few lines so a shader can copy it.
#include "lightbox/raycast/RayGeneration.h"

#include "lightbox/raycast/EndoscopeCamera.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lightbox::raycast {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Pixel centre to [-1, 1] with +1 at the right / top.
double ndcX(double px, int width) { return 2.0 * px / width - 1.0; }
double ndcY(double py, int height) { return 1.0 - 2.0 * py / height; }

}  // namespace

CameraBasis cameraBasis(const Camera& c) {
    CameraBasis b;
    b.forward = normalize(c.lookAt - c.eye);
    b.right = normalize(cross(b.forward, c.up));
    b.up = cross(b.right, b.forward);
    return b;
}

Ray pinholeRay(const Camera& c, int width, int height, double px, double py) {
    const CameraBasis b = cameraBasis(c);
    const double th = std::tan(0.5 * c.fovYDeg * kDegToRad);
    const double aspect = double(width) / height;
    const double x = ndcX(px + 0.5, width) * th * aspect;
    const double y = ndcY(py + 0.5, height) * th;
    return {c.eye, normalize(b.forward + b.right * x + b.up * y), 0, kInfinity};
}

Ray orthographicRay(const Camera& c, int width, int height, double px, double py) {
    const CameraBasis b = cameraBasis(c);
    const double half = 0.5 * c.heightMm;
    const double aspect = double(width) / height;
    const Vec3 o = c.eye + b.right * (ndcX(px + 0.5, width) * half * aspect) +
                   b.up * (ndcY(py + 0.5, height) * half);
    return {o, b.forward, 0, kInfinity};
}

Ray cameraRay(const Camera& c, int width, int height, double px, double py) {
    if (c.type == display::CameraType::Endoscope)
        throw std::invalid_argument("an endoscope camera needs the endoscope display");
    return c.type == display::CameraType::Pinhole ? pinholeRay(c, width, height, px, py)
                                                  : orthographicRay(c, width, height, px, py);
}

Ray stereoRay(const Camera& c, double eyeSeparationMm, int eye, int width, int height,
              double px, double py) {
    if (c.type == display::CameraType::Endoscope)
        throw std::invalid_argument("an endoscope camera needs the endoscope display");
    const CameraBasis b = cameraBasis(c);
    const double focal = length(c.lookAt - c.eye);
    const Ray centre = cameraRay(c, width, height, px, py);
    // The centre ray's point on the focal plane (forward distance = focal).
    const Vec3 q = centre.origin + centre.dir * (focal / dot(centre.dir, b.forward));
    const double side = eye == 0 ? -0.5 : 0.5;
    const Vec3 o = centre.origin + b.right * (side * eyeSeparationMm);
    if (c.type == display::CameraType::Orthographic) return {o, centre.dir, 0, kInfinity};
    return {o, normalize(q - o), 0, kInfinity};
}

Vec3 projectorScreenPoint(const display::LightFieldDisplay& d, int p, double px, double py) {
    const display::Projector& pr = d.projectors.at(std::size_t(p));
    const double u = (px + 0.5) / d.projectorWidth;
    const double v = (py + 0.5) / d.projectorHeight;  // 0 at the top row
    const double sx = pr.emitter.x + pr.imageMinX + u * (pr.imageMaxX - pr.imageMinX);
    const double sy = pr.emitter.y + pr.imageMaxY - v * (pr.imageMaxY - pr.imageMinY);
    return {sx, sy, 0};
}

Ray projectorRay(const display::LightFieldDisplay& d, int p, double px, double py) {
    const Vec3 e = d.projectors.at(std::size_t(p)).emitter;
    const Vec3 s = projectorScreenPoint(d, p, px, py);
    const Vec3 dir{(s.x - e.x) / e.z, (s.y - d.viewerHeightMm) / d.viewerDistanceMm, -1.0};
    return {s, normalize(dir), -kInfinity, kInfinity};
}

McopProjection mcopProject(const display::LightFieldDisplay& d, int p, Vec3 point) {
    const display::Projector& pr = d.projectors.at(std::size_t(p));
    const Vec3 e = pr.emitter;
    const double vy = d.viewerHeightMm, vz = d.viewerDistanceMm;
    McopProjection r;
    r.sx = e.x - e.z * (e.x - point.x) / (e.z - point.z);
    r.sy = vy - vz * (vy - point.y) / (vz - point.z);
    r.hx = ((r.sx - e.x) * 2 - (pr.imageMaxX + pr.imageMinX)) / (pr.imageMaxX - pr.imageMinX);
    r.hy = ((r.sy - e.y) * 2 - (pr.imageMaxY + pr.imageMinY)) / (pr.imageMaxY - pr.imageMinY);
    r.hz = -point.z / vz;
    return r;
}

int lenticularViewIndex(const display::LenticularDisplay& d, int x, int y, int subpixel) {
    const double xs = x + (subpixel + 0.5) / 3.0 - d.offsetPx - y * d.slant;
    const double lens = xs * d.pixelPitchMm / d.lensPitchMm;
    const double phase = lens - std::floor(lens);  // [0, 1) across one lens
    const int v = static_cast<int>(std::floor(phase * d.views));
    return v < 0 ? 0 : (v >= d.views ? d.views - 1 : v);
}

double lenticularCameraX(const display::LenticularDisplay& d, int view) {
    const double dV = d.pixelPitchMm * d.viewingDistanceMm / d.gapMm;
    return -(view - 0.5 * (d.views - 1)) * dV;
}

Ray lenticularRay(const display::LenticularDisplay& d, int x, int y, int subpixel) {
    const int view = lenticularViewIndex(d, x, y, subpixel);
    const Vec3 cam{lenticularCameraX(d, view), 0, d.viewingDistanceMm};
    const double w = d.width * d.pixelPitchMm, h = d.height * d.pixelPitchMm;
    const Vec3 p{(x + (subpixel + 0.5) / 3.0) * d.pixelPitchMm - 0.5 * w,
                 0.5 * h - (y + 0.5) * d.pixelPitchMm, 0};
    return {cam, normalize(p - cam), 0, kInfinity};
}

void quiltTileOrigin(const display::QuiltDisplay& d, int view, int& x0, int& y0) {
    x0 = (view % d.columns) * d.viewWidth;
    y0 = (d.rows - 1 - view / d.columns) * d.viewHeight;
}

Ray quiltRay(const display::QuiltDisplay& d, int view, double px, double py) {
    const double cone = d.viewConeDeg * kDegToRad;
    const double angle = -0.5 * cone + cone * view / (d.views - 1);
    const Vec3 cam{d.viewingDistanceMm * std::tan(angle), 0, d.viewingDistanceMm};
    const Vec3 p{((px + 0.5) / d.viewWidth - 0.5) * d.screenWidthMm,
                 (0.5 - (py + 0.5) / d.viewHeight) * d.screenHeightMm, 0};
    return {cam, normalize(p - cam), 0, kInfinity};
}

Ray displayRay(const DisplayModel& d, const Camera* sceneCamera, int image, double px, double py,
               int subpixel) {
    using display::DisplayKind;
    switch (d.kind) {
    case DisplayKind::Mono: {
        const Camera* c = d.mono.camera ? &*d.mono.camera : sceneCamera;
        if (!c) throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        return cameraRay(*c, d.mono.width, d.mono.height, px, py);
    }
    case DisplayKind::Stereo:
        if (!sceneCamera)
            throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        return stereoRay(*sceneCamera, d.stereo.eyeSeparationMm, image, d.stereo.width,
                         d.stereo.height, px, py);
    case DisplayKind::LightField: return projectorRay(d.lightField, image, px, py);
    case DisplayKind::Lenticular:
        return lenticularRay(d.lenticular, int(px), int(py), subpixel);
    case DisplayKind::Quilt: return quiltRay(d.quilt, image, px, py);
    case DisplayKind::Endoscope: {
        if (!sceneCamera)
            throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        const auto r =
            endoscopeRay(*sceneCamera, d.endoscope.width, d.endoscope.height, px, py);
        return r ? *r : Ray{sceneCamera->eye, {0, 0, -1}, 0, -1};
    }
    }
    throw std::invalid_argument("unknown display kind");
}

}  // namespace lightbox::raycast
