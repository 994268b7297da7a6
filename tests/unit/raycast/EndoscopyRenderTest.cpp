/// @brief The endoscopy mode of the reference against closed forms: first-hit depth and
/// normals inside an analytic tube, a distorted lens against the undistorted render resampled
/// through the lens model, thin oblique walls against a brute-force march of the same
/// trilinear field, a tip inside tissue, and background objects fused behind the foreground.
#include "AnalyticVolume.h"

#include "lightbox/display/Scene.h"
#include "lightbox/raycast/EndoscopeCamera.h"
#include "lightbox/raycast/FirstHit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace lightbox;
using namespace lightbox::raycast;
using raycast::test::rotation;

namespace {

constexpr double kDeg = std::numbers::pi / 180;
// Named tolerances. The tube's field is linear in r, so trilinear interpolation moves its
// iso surface radially by at most h^2 / (8 r) over a cell (the trace of r's Hessian is 1 / r,
// and a cell at the wall reaches r = R - sqrt(3)/2): 0.0095 voxel at R = 14. Along a ray that meets the wall at angle beta from its normal the depth
// moves by that over cos(beta); the issue allows 0.05 voxel of depth.
constexpr double kTubeRadius = 14;
constexpr double kRadialErrorVoxels = 1.0 / (8 * (kTubeRadius - 0.87));  // r over a cell
constexpr double kDepthErrorVoxels = 0.05;
constexpr double kNormalErrorDeg = 2;
// Resampling the undistorted depth image (256 px, about 0.1 mm a pixel on the wall) bilinearly
// errs by h^2 |D''| / 8 where depth is smooth; the trilinear iso surface has kinks at cell
// faces, so allow a few times the 0.008 mm measured. Ignoring the lens model errs by mm.
constexpr double kResampledDepthErrorMm = 0.02;

display::DisplayModel endoscopeDisplay(int size) {
    display::DisplayModel d;
    d.kind = display::DisplayKind::Endoscope;
    d.endoscope.width = d.endoscope.height = size;
    return d;
}

display::Camera scope(Vec3 eye, Vec3 axis, Vec3 up, double fov, double viewAngle) {
    display::Camera c;
    c.type = display::CameraType::Endoscope;
    c.eye = eye;
    c.lookAt = eye + axis;
    c.up = up;
    c.fovDeg = fov;
    c.viewAngleDeg = viewAngle;
    return c;
}

// A straight tube of radius R about the line c + s a, air inside (below the threshold),
// tissue outside: I = T + slope * (r - R) in world mm.
struct Tube {
    Vec3 c{0, 0, 0};
    Vec3 a = normalize(Vec3{1, 0.35, 0.2});
    double radius = kTubeRadius;
    double threshold = -500, slope = 100;
    double r(Vec3 p) const {
        const Vec3 q = p - c;
        return length(q - a * dot(q, a));
    }
    double operator()(Vec3 p) const { return threshold + slope * (r(p) - radius); }
    /// The exit distance of a ray from inside: |w0 + t w|^2 = R^2 across the axis.
    double hit(Vec3 o, Vec3 d) const {
        const Vec3 q = o - c;
        const Vec3 w0 = q - a * dot(q, a), w = d - a * dot(d, a);
        const double A = dot(w, w), B = 2 * dot(w0, w), C = dot(w0, w0) - radius * radius;
        return (-B + std::sqrt(B * B - 4 * A * C)) / (2 * A);
    }
    Vec3 radial(Vec3 p) const {
        const Vec3 q = p - c;
        return normalize(q - a * dot(q, a));
    }
};

// 80^3 voxels of 1 mm, rotated against the world so that no ray or the tube's axis follows
// the grid.
test::PlacedVolume tubeVolume(const Tube& tube) {
    return test::placeVolume({80, 80, 80}, {1, 1, 1}, rotation({0, 0, 1}, 10), {0, 0, 0},
                             rotation({1, 0.4, 0.2}, 17), {0, 0, 0},
                             [&](Vec3 p) { return tube(p); });
}

RenderSetup endoscopySetup(const test::PlacedVolume& pv, double threshold,
                           const display::DisplayModel& d) {
    display::Scene scene;
    scene.mode = display::RenderMode::Endoscopy;
    scene.model = pv.model;
    scene.foreground.threshold = threshold;
    return makeRenderSetup(scene, pv.volume.geometry, {}, &d);
}

double bilinear(const RenderedImage& img, double px, double py, bool& ok) {
    const double x = std::clamp(px, 0.0, img.width - 1.0), y = std::clamp(py, 0.0, img.height - 1.0);
    const int x0 = std::min(int(x), img.width - 2), y0 = std::min(int(y), img.height - 2);
    const double fx = x - x0, fy = y - y0;
    ok = true;
    double sum = 0;
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
            const RayResult& r = img.at(x0 + i, y0 + j);
            ok = ok && r.hit;
            sum += (i ? fx : 1 - fx) * (j ? fy : 1 - fy) * r.depth;
        }
    return sum;
}

}  // namespace

TEST(EndoscopyRender, TubeDepthAndNormalsMatchTheClosedForm) {
    const Tube tube;
    const test::PlacedVolume pv = tubeVolume(tube);
    const auto d = endoscopeDisplay(96);
    const RenderSetup setup = endoscopySetup(pv, tube.threshold, d);
    // Off the axis, along it, and an angled scope looking at the wall.
    const Vec3 eye = tube.c + Vec3{0.5, -1.2, 0.8};
    const Vec3 up = normalize(cross(tube.a, Vec3{0, 0, 1}));
    for (double viewAngle : {30.0, 70.0}) {
        const display::Camera cam = scope(eye, tube.a, up, 90, viewAngle);
        const RenderedImage img = renderImage(setup, pv.volume, d, &cam, 0, 2);
        const EndoscopeLens lens = endoscopeLens(cam, 96, 96);
        int compared = 0;
        double worstDepth = 0, worstNormal = 0, worstRadial = 0;
        for (int y = 0; y < 96; ++y)
            for (int x = 0; x < 96; ++x) {
                const RayResult& r = img.at(x, y);
                const auto ray = endoscopeRay(lens, x, y);
                if (!ray) {
                    EXPECT_FALSE(r.hit);
                    EXPECT_EQ(r.depth, -1);
                    continue;
                }
                const double t = tube.hit(ray->origin, ray->dir);
                const Vec3 p = ray->origin + ray->dir * t;
                // Only where the wall lies inside the grid (1 voxel from the faces).
                const Vec3 pvx = setup.worldToVoxel.transformPoint(p);
                const bool interior = pvx.x > 1 && pvx.y > 1 && pvx.z > 1 && pvx.x < 78 &&
                                      pvx.y < 78 && pvx.z < 78;
                if (!interior) continue;
                ++compared;
                ASSERT_TRUE(r.hit) << x << " " << y;
                worstDepth = std::max(worstDepth, std::abs(r.depth - t));
                const Vec3 hitPoint = ray->origin + ray->dir * r.depth;
                worstRadial = std::max(worstRadial, std::abs(tube.r(hitPoint) - tube.radius));
                const Vec3 n = surfaceNormal(setup, pv.volume, hitPoint);
                const double angle =
                    std::acos(std::clamp(dot(n, tube.radial(hitPoint)), -1.0, 1.0)) / kDeg;
                worstNormal = std::max(worstNormal, angle);
                EXPECT_TRUE(std::isfinite(r.color.r) && r.color.a == 1);
            }
        EXPECT_GT(compared, 4000) << viewAngle;
        EXPECT_LE(worstDepth, kDepthErrorVoxels * setup.voxelMm) << viewAngle;
        EXPECT_LE(worstRadial, kRadialErrorVoxels * setup.voxelMm) << viewAngle;
        EXPECT_LE(worstNormal, kNormalErrorDeg) << viewAngle;
        RecordProperty("worst_depth_error_mm_" + std::to_string(int(viewAngle)),
                       std::to_string(worstDepth));
        RecordProperty("worst_normal_error_deg_" + std::to_string(int(viewAngle)),
                       std::to_string(worstNormal));
    }
}

TEST(EndoscopyRender, DistortedEqualsUndistortedResampledThroughTheLens) {
    const Tube tube;
    const test::PlacedVolume pv = tubeVolume(tube);
    const Vec3 eye = tube.c + Vec3{0.5, -1.2, 0.8};
    const Vec3 up = normalize(cross(tube.a, Vec3{0, 0, 1}));
    display::Camera barrel = scope(eye, tube.a, up, 80, 45);
    barrel.distortion = {-0.12, 0.01};
    const auto dd = endoscopeDisplay(128);
    const EndoscopeLens bl = endoscopeLens(barrel, 128, 128);
    // The undistorted camera that sees every distorted ray: tan(fov/2) = rMax * T.
    display::Camera flat = barrel;
    flat.distortion = {0, 0};
    flat.fovDeg = 2 * std::atan(bl.rMax * bl.tanHalfFov) / kDeg + 1;
    const auto du = endoscopeDisplay(256);
    const EndoscopeLens fl = endoscopeLens(flat, 256, 256);
    const RenderSetup setup = endoscopySetup(pv, tube.threshold, dd);
    const RenderedImage distorted = renderImage(setup, pv.volume, dd, &barrel, 0, 2);
    const RenderedImage undistorted = renderImage(setup, pv.volume, du, &flat, 0, 2);
    int compared = 0;
    double worst = 0, worstNaive = 0;
    display::Camera naiveCam = barrel;
    naiveCam.distortion = {0, 0};
    const EndoscopeLens naiveLens = endoscopeLens(naiveCam, 128, 128);
    for (int y = 0; y < 128; ++y)
        for (int x = 0; x < 128; ++x) {
            const auto ray = endoscopeRay(bl, x, y);
            const RayResult& r = distorted.at(x, y);
            if (!ray || !r.hit) continue;
            // Away from the grid's faces, where clamp-to-edge bends the wall.
            const Vec3 q = setup.worldToVoxel.transformPoint(ray->origin + ray->dir * r.depth);
            if (!(q.x > 2 && q.y > 2 && q.z > 2 && q.x < 77 && q.y < 77 && q.z < 77)) continue;
            const auto at = endoscopeProject(fl, ray->dir);
            ASSERT_TRUE(at.has_value()) << x << " " << y;
            bool ok = false;
            const double depth = bilinear(undistorted, (*at)[0], (*at)[1], ok);
            if (!ok) continue;  // a neighbour missed the wall (outside the grid)
            ++compared;
            worst = std::max(worst, std::abs(depth - r.depth));
            // The same pixel resampled as if the lens had no distortion: far off.
            const auto naive = endoscopeProject(fl, endoscopeRay(naiveLens, x, y)->dir);
            const double d2 = bilinear(undistorted, (*naive)[0], (*naive)[1], ok);
            if (ok) worstNaive = std::max(worstNaive, std::abs(d2 - r.depth));
        }
    EXPECT_GT(compared, 8000);
    EXPECT_LE(worst, kResampledDepthErrorMm);
    EXPECT_GT(worstNaive, 20 * kResampledDepthErrorMm);
    RecordProperty("worst_resampled_depth_error_mm", std::to_string(worst));
}

TEST(EndoscopyRender, ThinObliqueWallHitMaskEqualsABruteForceMarch) {
    // A one-voxel wall: voxels whose centre lies within half a voxel of a plane, 1000 inside,
    // -1000 outside, a threshold of 300 (a thinner shell than the mid-value, with the holes a
    // digital plane leaves between diagonal neighbours).
    const double threshold = 300;
    for (double incidence : {0.0, 20.0, 40.0, 60.0, 75.0, 85.0}) {
        const Vec3 normal = normalize(Vec3{0.31, 0.87, 0.38});
        const test::PlacedVolume pv = test::placeVolume(
            {40, 40, 40}, {1, 1, 1}, rotation({0, 0, 1}, 0), {0, 0, 0}, rotation({0, 0, 1}, 0),
            {0, 0, 0}, [&](Vec3 p) { return std::abs(dot(p, normal)) < 0.5 ? 1000.0 : -1000.0; });
        const auto d = endoscopeDisplay(48);
        const RenderSetup setup = endoscopySetup(pv, threshold, d);
        // The view direction at `incidence` from the wall's normal, looking at its middle.
        const Vec3 side = normalize(cross(normal, Vec3{0, 0, 1}));
        const Vec3 view = normal * -std::cos(incidence * kDeg) + side * std::sin(incidence * kDeg);
        const display::Camera cam =
            scope(Vec3{0, 0, 0} - view * 12.0, view, cross(side, normal), 12, 0);
        const EndoscopeLens lens = endoscopeLens(cam, 48, 48);
        const RenderedImage img = renderImage(setup, pv.volume, d, &cam, 0, 2);
        int mismatches = 0, hits = 0, rays = 0, slivers = 0;
        for (int y = 0; y < 48; ++y)
            for (int x = 0; x < 48; ++x) {
                const auto ray = endoscopeRay(lens, x, y);
                if (!ray) continue;
                ++rays;
                const Interval iv = volumeInterval(setup, pv.volume, *ray);
                const Vec3 ov = setup.worldToVoxel.transformPoint(ray->origin);
                const Vec3 dv = setup.worldToVoxel.transformVector(ray->dir);
                bool brute = false;
                double tBrute = 0;
                const double dt = 0.01 * setup.voxelMm;
                for (double t = iv.t0; !brute && t <= iv.t1; t += dt)
                    if (sampleTrilinear(pv.volume, ov + dv * t) >= threshold) {
                        brute = true;
                        tBrute = t;
                    }
                const RayResult& r = img.at(x, y);
                hits += r.hit;
                if (r.hit != brute) {
                    ++mismatches;
                    ADD_FAILURE() << "incidence " << incidence << " pixel " << x << " " << y
                                  << " exact " << r.hit << " brute " << brute;
                } else if (brute) {
                    // The march finds the crossing within one of its steps after the exact
                    // one, unless the exact one is a sliver above the threshold thinner than
                    // the march's step, which the march stepped over.
                    EXPECT_LE(r.depth, tBrute + 1e-9);
                    if (r.depth < tBrute - dt - 1e-9) {
                        ++slivers;
                        EXPECT_GE(sampleTrilinear(pv.volume, ov + dv * (r.depth + 1e-9)),
                                  threshold - 1e-6);
                        double extent = 0;
                        while (extent < dt &&
                               sampleTrilinear(pv.volume, ov + dv * (r.depth + extent + 1e-9)) >=
                                   threshold)
                            extent += 1e-5;
                        EXPECT_LT(extent, dt) << x << " " << y;
                    }
                }
            }
        EXPECT_EQ(mismatches, 0) << incidence;
        EXPECT_GT(hits, 0) << incidence;
        RecordProperty("hits_at_" + std::to_string(int(incidence)),
                       std::to_string(hits) + "/" + std::to_string(rays) + ", " +
                           std::to_string(slivers) + " slivers");
    }
}

TEST(EndoscopyRender, TipInsideTissueHitsAtTheRayStart) {
    // Solid tissue (400 HU) with a smooth bump; the tip sits inside it.
    const test::PlacedVolume pv = test::placeVolume(
        {24, 24, 24}, {1, 1, 1}, rotation({0, 0, 1}, 0), {0, 0, 0}, rotation({0, 0, 1}, 0),
        {0, 0, 0}, [](Vec3 p) { return 400.0 + 10 * p.x; });
    const auto d = endoscopeDisplay(32);
    const RenderSetup setup = endoscopySetup(pv, -500, d);
    for (double nearMm : {0.0, 2.0}) {
        display::Camera cam = scope({1, 2, 3}, {0, 0, 1}, {0, 1, 0}, 140, 70);
        cam.nearMm = nearMm;
        const RenderedImage img = renderImage(setup, pv.volume, d, &cam, 0, 2);
        int inside = 0;
        for (const RayResult& r : img.pixels) {
            EXPECT_TRUE(std::isfinite(r.color.r) && std::isfinite(r.color.g) &&
                        std::isfinite(r.color.b) && std::isfinite(r.depth));
            if (r.depth == -1) continue;  // outside the lens circle
            ++inside;
            EXPECT_TRUE(r.hit);
            EXPECT_EQ(r.depth, nearMm);
        }
        EXPECT_GT(inside, 700);
    }
    // A uniform block has no gradient: the colour stays the unshaded foreground, not NaN.
    const test::PlacedVolume flat = test::placeVolume(
        {8, 8, 8}, {1, 1, 1}, rotation({0, 0, 1}, 0), {0, 0, 0}, rotation({0, 0, 1}, 0),
        {0, 0, 0}, [](Vec3) { return 100.0; });
    const RenderSetup fs = endoscopySetup(flat, -500, d);
    const display::Camera cam = scope({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, 90, 0);
    const RayResult r = traceRay(fs, flat.volume, *endoscopeRay(cam, 32, 32, 16, 16));
    EXPECT_TRUE(r.hit);
    EXPECT_EQ(r.depth, 0);
    EXPECT_EQ(r.color.r, fs.foreground.color[0]);
}

TEST(EndoscopyRender, CubicCrossingFindsThinPeaksASampleWouldStepOver) {
    // -(s - 0.5)^2 + 1e-6 reaches 0 only on [0.499, 0.501]: samples at 0.1 miss it.
    const CellCubic c{-0.25 + 1e-6, 1, -1, 0};
    const auto s = firstCubicCrossing(c, 1, 0);
    ASSERT_TRUE(s.has_value());
    EXPECT_NEAR(*s, 0.499, 1e-9);
    EXPECT_FALSE(firstCubicCrossing({-0.25 - 1e-6, 1, -1, 0}, 1, 0).has_value());
    // A cubic with two extrema inside, the crossing after the second.
    const CellCubic w{-1, 3, -4.5, 2};  // 2 s^3 - 4.5 s^2 + 3 s - 1
    const auto t = firstCubicCrossing(w, 2, 0);
    ASSERT_TRUE(t.has_value());
    EXPECT_NEAR(evaluateCubic(w, *t), 0, 1e-12);
    for (double q = 0; q < *t - 1e-9; q += 1e-4) ASSERT_LT(evaluateCubic(w, q), 0) << q;
}

TEST(EndoscopyRender, BackgroundFusionFollowsTheGapMonotonically) {
    // Foreground: the plane z = 10 mm (tissue beyond) for x > 12; background object: label 7,
    // whose signed distance field (negative inside) puts its surface at z = 10 + gap for
    // y > 12. Rays along +z meet either, both, or neither.
    const double zf = 10;
    display::Scene scene;
    scene.mode = display::RenderMode::Endoscopy;
    scene.shading = {1, 0, 0, 24};  // flat: colours compose exactly
    scene.foreground.color = {1, 0, 0};
    scene.background = {{7, {0, 1, 0}, 0, true}};
    double lastRed = -1;
    for (double gap : {0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0}) {
        test::PlacedVolume pv = test::placeVolume(
            {24, 24, 60}, {1, 1, 1}, rotation({0, 0, 1}, 0), {11.5, 11.5, 29.5},
            rotation({0, 0, 1}, 0), {11.5, 11.5, 29.5},
            [&](Vec3 p) { return p.x > 12 ? -500 + 100 * (p.z - zf) : -1000.0; });
        const auto& g = pv.volume.geometry;
        DenseVolume::LabelDistanceField f;
        f.label = 7;
        for (std::int64_t k = 0; k < g.dims[2]; ++k)
            for (std::int64_t j = 0; j < g.dims[1]; ++j)
                for (std::int64_t i = 0; i < g.dims[0]; ++i)
                    f.distanceMm.push_back(j > 12 ? float(zf + gap - k) : 100.0f);
        pv.volume.labelDistances.push_back(f);
        scene.model = pv.model;
        const RenderSetup s = makeRenderSetup(scene, g, {}, nullptr);
        requireBackgroundFields(s, pv.volume);
        auto along = [&](double x, double y) {
            return traceRay(s, pv.volume, Ray{{x, y, 0.5}, {0, 0, 1}, 0, kInfinity});
        };
        // Both: the foreground with opacity a(gap) over the background.
        const RayResult both = along(18.3, 18.6);
        const double a = s.fusion.opacity(gap);
        ASSERT_TRUE(both.hit);
        EXPECT_NEAR(both.depth, zf - 0.5, 1e-9);
        EXPECT_NEAR(both.color.r, a, 1e-9) << gap;
        EXPECT_NEAR(both.color.g, 1 - a, 1e-9) << gap;
        EXPECT_GT(both.color.r, lastRed) << gap;  // strictly monotone in the gap
        lastRed = both.color.r;
        // Background alone where no foreground is hit (x < 12), depth -1 (no foreground).
        const RayResult bgOnly = along(5.2, 18.6);
        EXPECT_TRUE(bgOnly.hit);
        EXPECT_EQ(bgOnly.depth, -1);
        EXPECT_NEAR(bgOnly.color.g, 1, 1e-12);
        EXPECT_NEAR(bgOnly.color.r, 0, 1e-12);
        // Foreground alone where no object lies behind it (y < 12).
        const RayResult fgOnly = along(18.3, 5.4);
        EXPECT_NEAR(fgOnly.color.r, 1, 1e-12);
        EXPECT_NEAR(fgOnly.color.g, 0, 1e-12);
        EXPECT_NEAR(fgOnly.depth, zf - 0.5, 1e-9);
    }
    // a(dz) itself: from opacity_near at contact towards opacity_far, monotone.
    const display::Fusion fu;
    EXPECT_EQ(fu.opacity(0), fu.opacityNear);
    EXPECT_NEAR(fu.opacity(1e6), fu.opacityFar, 1e-12);
    for (double dz = 0; dz < 100; dz += 0.5) EXPECT_LT(fu.opacity(dz), fu.opacity(dz + 0.5));
    // A background object without a field is refused up front.
    const test::PlacedVolume bare = test::placeVolume(
        {8, 8, 8}, {1, 1, 1}, rotation({0, 0, 1}, 0), {0, 0, 0}, rotation({0, 0, 1}, 0),
        {0, 0, 0}, [](Vec3) { return -1000.0; });
    const RenderSetup s = makeRenderSetup(scene, bare.volume.geometry, {}, nullptr);
    EXPECT_THROW(requireBackgroundFields(s, bare.volume), std::invalid_argument);
}
