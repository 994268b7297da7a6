/// @brief Frusta of display tiles from their corner rays, and conservative culling tests.
#include "lightbox/loader/ViewVolume.h"

#include "lightbox/raycast/EndoscopeCamera.h"
#include "lightbox/raycast/RayGeneration.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lightbox::loader {

namespace {

using display::cross;
using display::dot;
using display::DisplayKind;
using raycast::Ray;

/// The plane holding two edge rays of an image, oriented so that `inside` is kept. Two rays
/// of one image edge are coplanar for every camera model here (a pinhole's meet at the eye,
/// an MCOP edge's x or y depends on z alone, an orthographic edge's are parallel).
HalfSpace edgePlane(const Ray& a, const Ray& b, const Vec3& inside) {
    Vec3 n = cross(a.dir, b.dir);
    if (display::length(n) < 1e-12) n = cross(a.dir, b.origin - a.origin);
    n = display::normalize(n);
    HalfSpace h{n, -dot(n, a.origin)};
    if (h.eval(inside) < 0) h = {-n, -h.offset};
    return h;
}

/// A point on the ray well inside the image's swept region.
Vec3 interiorPoint(const Ray& r) {
    const double t0 = std::isfinite(r.tMin) ? r.tMin : 0.0;
    return r.origin + r.dir * (t0 + 100.0);
}

Frustum imageFrustum(const display::DisplayModel& d, const display::Camera* cam, int image) {
    const double w = d.imageWidth(), h = d.imageHeight();
    // Pixel centres sit at +0.5, so -0.5 and size-0.5 are the image's outer edges.
    const std::array<Ray, 4> c{raycast::displayRay(d, cam, image, -0.5, -0.5),
                               raycast::displayRay(d, cam, image, w - 0.5, -0.5),
                               raycast::displayRay(d, cam, image, w - 0.5, h - 0.5),
                               raycast::displayRay(d, cam, image, -0.5, h - 0.5)};
    const Ray centre = raycast::displayRay(d, cam, image, 0.5 * w - 0.5, 0.5 * h - 0.5);
    const Vec3 inside = interiorPoint(centre);
    Frustum f;
    for (int i = 0; i < 4; ++i) f.planes.push_back(edgePlane(c[i], c[(i + 1) % 4], inside));
    if (d.kind == DisplayKind::LightField) {
        const auto& lf = d.lightField;
        f.zMin = lf.projectors.at(std::size_t(image)).emitter.z;
        f.zMax = lf.viewerDistanceMm;
    } else if (std::isfinite(centre.tMin)) {
        // Rays start at the camera: nothing behind it is seen.
        f.planes.push_back({centre.dir, -dot(centre.dir, centre.origin + centre.dir *
                                                               centre.tMin)});
    }
    return f;
}

Frustum lenticularViewFrustum(const display::LenticularDisplay& d, int view) {
    const Vec3 cam{raycast::lenticularCameraX(d, view), 0, d.viewingDistanceMm};
    const double w = 0.5 * d.width * d.pixelPitchMm, h = 0.5 * d.height * d.pixelPitchMm;
    const std::array<Vec3, 4> p{Vec3{-w, h, 0}, Vec3{w, h, 0}, Vec3{w, -h, 0}, Vec3{-w, -h, 0}};
    auto ray = [&](const Vec3& q) { return Ray{cam, display::normalize(q - cam), 0, 0}; };
    const Vec3 inside{0, 0, -100};
    Frustum f;
    for (int i = 0; i < 4; ++i)
        f.planes.push_back(edgePlane(ray(p[i]), ray(p[(i + 1) % 4]), inside));
    const Vec3 fwd = display::normalize(Vec3{0, 0, 0} - cam);
    f.planes.push_back({fwd, -dot(fwd, cam)});
    return f;
}

/// Sides of the pyramid that stands in for an endoscope's ray cone.
constexpr int kConeSides = 12;

/// A pyramid holding the cone: kConeSides planes through the apex, each tangent to the cone
/// along one generator, so every point of the cone lies inside all of them (for a generator at
/// angle a <= h from the axis, n . (p - apex) >= t sin(h - a) >= 0), plus the plane the rays
/// start beyond (t >= tMin along a ray at most h off the axis is >= tMin cos h along it). The
/// image's corner rays would not do: a round, distorted image has no ray at its corners.
Frustum coneFrustum(const raycast::RayCone& c) {
    const Vec3 a = c.axis;
    const Vec3 helper = std::abs(a.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    const Vec3 u = display::normalize(cross(a, helper)), v = cross(a, u);
    const double s = std::sin(c.halfAngleRad), co = std::cos(c.halfAngleRad);
    Frustum f;
    for (int i = 0; i < kConeSides; ++i) {
        const double phi = 2 * std::numbers::pi * i / kConeSides;
        const Vec3 n = a * s - (u * std::cos(phi) + v * std::sin(phi)) * co;
        f.planes.push_back({n, -dot(n, c.apex)});
    }
    f.planes.push_back({a, -dot(a, c.apex) - std::max(0.0, c.tMin) * co});
    return f;
}

bool allOutside(const HalfSpace& h, const std::array<Vec3, 8>& corners) {
    for (const Vec3& p : corners)
        if (h.eval(p) >= 0) return false;
    return true;
}

}  // namespace

std::vector<Frustum> tileFrusta(const display::DisplayModel& d,
                                const display::Camera* sceneCamera,
                                const std::vector<int>& tiles) {
    std::vector<Frustum> out;
    if (d.kind == DisplayKind::Lenticular) {
        for (int v = 0; v < d.lenticular.views; ++v)
            out.push_back(lenticularViewFrustum(d.lenticular, v));
        return out;
    }
    if (d.kind == DisplayKind::Endoscope) {
        if (!sceneCamera)
            throw std::invalid_argument("display '" + d.name + "' needs a scene camera");
        out.push_back(coneFrustum(raycast::endoscopeRayCone(
            raycast::endoscopeLens(*sceneCamera, d.endoscope.width, d.endoscope.height))));
        return out;
    }
    std::vector<int> images = tiles;
    if (images.empty())
        for (int i = 0; i < d.imageCount(); ++i) images.push_back(i);
    for (int i : images) {
        if (i < 0 || i >= d.imageCount())
            throw std::invalid_argument("display '" + d.name + "' has no image " +
                                        std::to_string(i));
        out.push_back(imageFrustum(d, sceneCamera, i));
    }
    return out;
}

ViewVolume::ViewVolume(std::vector<Frustum> frusta, std::vector<HalfSpace> clips)
    : frusta_(std::move(frusta)), clips_(std::move(clips)) {}

ViewVolume ViewVolume::of(const display::DisplayModel& d, const display::Scene& scene,
                          const std::vector<int>& tiles) {
    const display::Camera* cam = scene.camera ? &*scene.camera : nullptr;
    std::vector<HalfSpace> clips;
    for (const auto& c : scene.clipPlanes) clips.push_back({c.normal, c.offset});
    if (d.kind == DisplayKind::LightField && d.lightField.depthRangeMm > 0) {
        clips.push_back({{0, 0, 1}, d.lightField.depthRangeMm});
        clips.push_back({{0, 0, -1}, d.lightField.depthRangeMm});
    }
    return ViewVolume(tileFrusta(d, cam, tiles), std::move(clips));
}

bool ViewVolume::mayIntersect(const std::array<Vec3, 8>& corners) const {
    for (const HalfSpace& c : clips_)
        if (allOutside(c, corners)) return false;
    for (const Frustum& f : frusta_) {
        bool inSlab = true;
        for (const Vec3& p : corners) inSlab = inSlab && p.z > f.zMin && p.z < f.zMax;
        if (!inSlab) return true;
        bool culled = false;
        for (const HalfSpace& h : f.planes) culled = culled || allOutside(h, corners);
        if (!culled) return true;
    }
    return false;
}

bool ViewVolume::contains(const Vec3& p) const {
    for (const HalfSpace& c : clips_)
        if (c.eval(p) < 0) return false;
    for (const Frustum& f : frusta_) {
        if (!(p.z > f.zMin && p.z < f.zMax)) return true;
        bool in = true;
        for (const HalfSpace& h : f.planes) in = in && h.eval(p) >= 0;
        if (in) return true;
    }
    return false;
}

}  // namespace lightbox::loader
