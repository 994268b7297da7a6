/// @brief The endoscope's ray model against its defining geometry: the pinhole it reduces to,
/// the tilt of an angled scope, the radial lens model and its inverse, the lens circle and the
/// bounding cone every pixel's ray must lie in.
#include "lightbox/display/Scene.h"
#include "lightbox/raycast/EndoscopeCamera.h"
#include "lightbox/raycast/LevelOfDetail.h"
#include "lightbox/raycast/RayFrame.h"
#include "lightbox/raycast/RayGeneration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace lightbox;
using namespace lightbox::raycast;

namespace {

const std::filesystem::path kConfig(LIGHTBOX_CONFIG_DIR);
constexpr double kDeg = std::numbers::pi / 180;

double angleDeg(Vec3 a, Vec3 b) {
    return std::acos(std::clamp(dot(normalize(a), normalize(b)), -1.0, 1.0)) / kDeg;
}

display::Camera scope(double fov, double viewAngle, double k1 = 0, double k2 = 0) {
    display::Camera c;
    c.type = display::CameraType::Endoscope;
    c.eye = {10, -20, 30};
    c.lookAt = {13, -16, 45};  // an oblique axis
    c.up = {0, 1, 0};
    c.fovDeg = fov;
    c.viewAngleDeg = viewAngle;
    c.distortion = {k1, k2};
    return c;
}

}  // namespace

TEST(EndoscopeCamera, UntiltedUndistortedIsThePinhole) {
    for (double fov : {30.0, 90.0, 140.0}) {
        const display::Camera e = scope(fov, 0);
        display::Camera p = e;
        p.type = display::CameraType::Pinhole;
        p.fovYDeg = fov;
        const EndoscopeLens lens = endoscopeLens(e, 64, 64);
        int inside = 0;
        for (int y = 0; y < 64; ++y)
            for (int x = 0; x < 64; ++x) {
                const auto r = endoscopeRay(lens, x, y);
                const double cx = x + 0.5 - 32, cy = y + 0.5 - 32;
                // The lens circle: pixel centres within half the width of the centre.
                ASSERT_EQ(r.has_value(), cx * cx + cy * cy <= 32.0 * 32.0) << x << " " << y;
                if (!r) continue;
                ++inside;
                const Ray q = pinholeRay(p, 64, 64, x, y);
                EXPECT_EQ(r->dir.x, q.dir.x);  // the same arithmetic, bit for bit
                EXPECT_EQ(r->dir.y, q.dir.y);
                EXPECT_EQ(r->dir.z, q.dir.z);
                EXPECT_EQ(r->origin.x, q.origin.x);
                EXPECT_EQ(r->tMin, 0);
            }
        EXPECT_NEAR(inside, std::numbers::pi * 32 * 32, 64);
    }
}

TEST(EndoscopeCamera, ViewAngleTiltsTheViewTowardsUp) {
    for (double a : {0.0, 30.0, 45.0, 70.0}) {
        const display::Camera c = scope(90, a);
        const EndoscopeLens lens = endoscopeLens(c, 512, 512);
        const Vec3 axis = normalize(c.lookAt - c.eye);
        // The image centre looks along the view direction, a degrees off the axis, in the
        // plane of the axis and up, on up's side.
        const Ray centre = *endoscopeRay(lens, 255.5, 255.5);
        EXPECT_NEAR(angleDeg(centre.dir, axis), a, 1e-9);
        const Vec3 right = normalize(cross(axis, c.up));
        EXPECT_NEAR(dot(centre.dir, right), 0, 1e-12);
        const Vec3 upInPlane = cross(right, axis);
        EXPECT_GE(dot(centre.dir, upInPlane), -1e-12);
        // Image right stays the axis' right; image up is right x view.
        EXPECT_NEAR(angleDeg(lens.right, right), 0, 1e-9);
        EXPECT_NEAR(dot(lens.up, lens.view), 0, 1e-12);
        EXPECT_NEAR(angleDeg(lens.up, cross(lens.right, lens.view)), 0, 1e-9);
        // The top row's middle ray is fov / 2 above the view direction (less half a pixel).
        const Ray top = *endoscopeRay(lens, 255.5, 0);
        const double tanTop = std::tan(45 * kDeg) * (1 - 1.0 / 512);
        EXPECT_NEAR(dot(top.dir, lens.up) / dot(top.dir, lens.view), tanTop, 1e-12);
    }
}

TEST(EndoscopeCamera, DistortionInverseMatchesTheForwardModel) {
    // Barrel, pincushion and a mixed lens; every pixel's ray projects back onto its pixel,
    // and its undistorted radius r satisfies rho = r (1 + k1 r^2 + k2 r^4).
    for (auto [k1, k2] : {std::pair{-0.1, 0.0}, {0.2, 0.05}, {-0.12, 0.01}, {-0.3, 0.0}}) {
        const EndoscopeLens lens = endoscopeLens(scope(100, 30, k1, k2), 96, 96);
        for (int y = 0; y < 96; y += 3)
            for (int x = 0; x < 96; x += 3) {
                const auto r = endoscopeRay(lens, x, y);
                double ix = 0, iy = 0;
                endoscopeImagePoint(lens, x, y, ix, iy);
                const double rho = std::hypot(ix, iy);
                ASSERT_EQ(r.has_value(), rho <= lens.rhoMax) << k1 << " " << x << " " << y;
                if (!r) continue;
                const auto back = endoscopeProject(lens, r->dir);
                ASSERT_TRUE(back.has_value());
                EXPECT_NEAR((*back)[0], x, 1e-7);
                EXPECT_NEAR((*back)[1], y, 1e-7);
                const auto ru = lensUndistort(lens, rho);
                ASSERT_TRUE(ru);
                EXPECT_NEAR(lensDistort(lens.distortion, *ru), rho, 1e-13);
                EXPECT_LE(*ru, lens.rFold);
            }
    }
}

TEST(EndoscopeCamera, BarrelWidensTheViewAndFoldsWhereTheModelStopsBeingMonotone) {
    // k1 = -0.1: g'(r) = 1 - 0.3 r^2 > 0 up to r = 1.826, where g = 1.217 > 1: the whole
    // circle is imaged and the edge sees further out than fov / 2.
    const EndoscopeLens mild = endoscopeLens(scope(90, 0, -0.1), 512, 512);
    EXPECT_NEAR(mild.rFold, 1 / std::sqrt(0.3), 1e-12);
    EXPECT_EQ(mild.rhoMax, 1.0);
    EXPECT_GT(mild.rMax, 1.0);
    EXPECT_NEAR(lensDistort(mild.distortion, mild.rMax), 1.0, 1e-12);
    const Ray edge = *endoscopeRay(mild, 511, 255.5);
    EXPECT_GT(angleDeg(edge.dir, mild.view), 45);
    // k1 = -0.3: the fold is at r = 1.054, g = 0.703: pixels beyond image radius 0.703 have no
    // ray (the lens' own image circle), and the inverse never leaves the increasing branch.
    const EndoscopeLens strong = endoscopeLens(scope(90, 0, -0.3), 512, 512);
    EXPECT_NEAR(strong.rFold, 1 / std::sqrt(0.9), 1e-12);
    EXPECT_NEAR(strong.rhoMax, strong.rFold * (1 - 0.3 * strong.rFold * strong.rFold), 1e-12);
    EXPECT_FALSE(endoscopeRay(strong, 511, 255.5).has_value());
    EXPECT_TRUE(endoscopeRay(strong, 256 + 0.69 * 256, 255.5).has_value());
    EXPECT_FALSE(lensUndistort(strong, 0.71).has_value());
    // At the fold itself g' = 0; the safeguarded iteration still lands on rFold.
    EXPECT_NEAR(*lensUndistort(strong, strong.rhoMax), strong.rFold, 1e-7);
    // k2 < 0 folds too (one positive root of 1 + 3 k1 s + 5 k2 s^2).
    const display::LensDistortion k{0.1, -0.2};
    const double s = lensFoldRadius(k) * lensFoldRadius(k);
    EXPECT_NEAR(1 + 3 * 0.1 * s - 5 * 0.2 * s * s, 0, 1e-12);
    EXPECT_EQ(lensFoldRadius({0.2, 0.05}), kInfinity);
    EXPECT_EQ(lensFoldRadius({0, 0}), kInfinity);
}

TEST(EndoscopeCamera, ConeHoldsEveryPixelRay) {
    // Dense sampling, sub-pixel positions included, out to the lens circle's edge.
    for (auto [fov, a, k1, k2] : {std::tuple{140.0, 70.0, -0.12, 0.01}, {90.0, 0.0, 0.0, 0.0},
                                  {120.0, 45.0, -0.3, 0.0}, {60.0, 30.0, 0.3, 0.1}}) {
        display::Camera c = scope(fov, a, k1, k2);
        c.nearMm = 2;
        const EndoscopeLens lens = endoscopeLens(c, 128, 128);
        const RayCone cone = endoscopeRayCone(lens);
        EXPECT_LT(cone.halfAngleRad, std::numbers::pi / 2);
        EXPECT_EQ(cone.tMin, 2);
        double worst = 0;
        for (double y = -0.5; y <= 127.5; y += 0.25)
            for (double x = -0.5; x <= 127.5; x += 0.25) {
                const auto r = endoscopeRay(lens, x, y);
                if (!r) continue;
                const double angle = std::acos(std::clamp(dot(r->dir, cone.axis), -1.0, 1.0));
                worst = std::max(worst, angle);
                ASSERT_LE(angle, cone.halfAngleRad) << x << " " << y;
                ASSERT_TRUE(cone.contains(r->origin + r->dir * 50.0));
                EXPECT_EQ(r->tMin, 2);
            }
        // Conservative but not loose: the edge of the lens circle reaches the bound.
        EXPECT_GT(worst, cone.halfAngleRad - 0.05);
        EXPECT_FALSE(cone.contains(lens.eye - cone.axis * 1.0));
    }
}

TEST(EndoscopeCamera, DisplayRayAndLevelOfDetail) {
    const auto d = display::loadDisplay(kConfig / "displays/endoscope-512.json");
    ASSERT_EQ(d.kind, display::DisplayKind::Endoscope);
    EXPECT_EQ(d.imageCount(), 1);
    const display::Camera c = scope(90, 30);
    const Ray corner = displayRay(d, &c, 0, 0, 0);
    EXPECT_TRUE(corner.empty());  // outside the lens circle
    const Ray centre = displayRay(d, &c, 0, 255.5, 255.5);
    EXPECT_FALSE(centre.empty());
    EXPECT_NEAR(angleDeg(centre.dir, endoscopeLens(c, 512, 512).view), 0, 1e-9);
    // A pinhole camera is refused on the endoscope display and an endoscope camera elsewhere.
    display::Camera pin = c;
    pin.type = display::CameraType::Pinhole;
    EXPECT_THROW(displayRay(d, &pin, 0, 1, 1), std::invalid_argument);
    const auto mono = display::loadDisplay(kConfig / "displays/mono-256.json");
    EXPECT_THROW(displayRay(mono, &c, 0, 1, 1), std::invalid_argument);
    EXPECT_THROW(rayFrame(d, &c, 0), std::invalid_argument);
    // LOD: the finest pixel of an undistorted 90 degree lens is at the edge of the circle,
    // where a pinhole's radial angular pixel shrinks by cos^2 (45 degrees): 2/512 * 1/2.
    const display::Camera flat = scope(90, 0);
    const double s = displayResolutionMm(d, &flat, flat.eye + Vec3{0, 0, 100});
    EXPECT_NEAR(s, 100 * (2.0 / 512) / 2, 100 * (2.0 / 512) / 2 * 1e-3);
}

TEST(EndoscopeCamera, ConeCullingKeepsEveryBrickADistortedRayMeets) {
    // Bricks of 8 mm over a 128 mm cube around the tip; every brick any pixel ray (sampled at
    // every pixel centre and edge) passes through within 100 mm must survive the cone test.
    for (auto [fov, a, k1, k2] : {std::tuple{140.0, 70.0, -0.12, 0.01}, {90.0, 0.0, -0.3, 0.0},
                                  {120.0, 30.0, 0.2, 0.05}}) {
        const display::Camera c = scope(fov, a, k1, k2);
        const EndoscopeLens lens = endoscopeLens(c, 64, 64);
        const RayCone cone = endoscopeRayCone(lens);
        constexpr int kBricks = 16;
        constexpr double kEdge = 8;
        const Vec3 origin = c.eye - Vec3{64, 64, 64};
        std::vector<char> met(kBricks * kBricks * kBricks, 0);
        for (double y = -0.5; y <= 63.5; y += 0.5)
            for (double x = -0.5; x <= 63.5; x += 0.5) {
                const auto r = endoscopeRay(lens, x, y);
                if (!r) continue;
                for (double t = 0; t < 100; t += 0.5) {
                    const Vec3 q = (r->origin + r->dir * t - origin) / kEdge;
                    const int i = int(std::floor(q.x)), j = int(std::floor(q.y)),
                              k = int(std::floor(q.z));
                    if (i < 0 || j < 0 || k < 0 || i >= kBricks || j >= kBricks || k >= kBricks)
                        break;
                    met[(k * kBricks + j) * kBricks + i] = 1;
                }
            }
        int kept = 0, culled = 0;
        for (int k = 0; k < kBricks; ++k)
            for (int j = 0; j < kBricks; ++j)
                for (int i = 0; i < kBricks; ++i) {
                    const Vec3 lo = origin + Vec3{double(i), double(j), double(k)} * kEdge;
                    const bool may = cone.mayIntersectBox(lo, lo + Vec3{kEdge, kEdge, kEdge});
                    if (met[(k * kBricks + j) * kBricks + i])
                        ASSERT_TRUE(may) << i << " " << j << " " << k;
                    (may ? kept : culled) += 1;
                }
        // And it culls: most of the cube lies outside a cone of at most ~80 degrees.
        EXPECT_GT(culled, kBricks * kBricks * kBricks / 4) << fov;
        RecordProperty("culled_" + std::to_string(int(fov)), std::to_string(culled));
    }
}
