/// @brief Ray models against their defining geometry: the contract camera convention, MCOP
/// rays against the seed's projection (eq. 1, 2), lenticular view slots, quilt and LOD rules.
#include "lightbox/display/Scene.h"
#include "lightbox/raycast/LevelOfDetail.h"
#include "lightbox/raycast/RayGeneration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

using namespace lightbox;
using namespace lightbox::raycast;

namespace {

const std::filesystem::path kConfig(LIGHTBOX_CONFIG_DIR);
constexpr double kDeg = std::numbers::pi / 180;

const char* kContractScene =
    R"({"mode":"xray", "camera":{"type":"pinhole","eye":[64,64,-400],"look_at":[64,64,64],)"
    R"("up":[0,-1,0],"fov_y_deg":20}, "model":{"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}})";

double angleDeg(Vec3 a, Vec3 b) {
    return std::acos(std::clamp(dot(normalize(a), normalize(b)), -1.0, 1.0)) / kDeg;
}

}  // namespace

TEST(RayGeneration, ContractCameraConvention) {
    const display::Camera c = *display::parseSceneText(kContractScene, "contract").camera;
    const auto d = display::loadDisplay(kConfig / "displays/mono-256.json");
    // forward +z, up (0,-1,0): right = forward x up = +x, image up = right x forward = -y.
    const Ray topMiddle = displayRay(d, &c, 0, 127.5, 0);  // between the two middle columns
    const Ray rightMiddle = displayRay(d, &c, 0, 255, 127.5);
    EXPECT_NEAR(topMiddle.dir.x, 0, 1e-12);
    EXPECT_LT(topMiddle.dir.y, 0);
    EXPECT_GT(rightMiddle.dir.x, 0);
    EXPECT_NEAR(rightMiddle.dir.y, 0, 1e-12);
    // Pixel centres at +0.5 and fov_y_deg the full angle: the top row's centre is half a
    // pixel inside the frustum edge.
    const double tanTop = std::tan(10 * kDeg) * (1 - 1.0 / 256);
    EXPECT_NEAR(-topMiddle.dir.y / topMiddle.dir.z, tanTop, 1e-12);
    EXPECT_DOUBLE_EQ(topMiddle.origin.z, -400);
    // The centre of the image looks straight at look_at.
    const Ray centre = pinholeRay(c, 256, 256, 127.5, 127.5);
    EXPECT_NEAR(angleDeg(centre.dir, {0, 0, 1}), 0, 1e-9);
}

TEST(RayGeneration, OrthographicAndStereo) {
    display::Camera c;
    c.type = display::CameraType::Orthographic;
    c.eye = {0, 0, 500};
    c.heightMm = 200;
    const Ray r = orthographicRay(c, 100, 100, 99, 0);
    EXPECT_NEAR(r.origin.x, 99, 1e-9);  // right edge: 0.995 * 100 mm
    EXPECT_NEAR(r.origin.y, 99, 1e-9);
    EXPECT_NEAR(r.dir.z, -1, 1e-15);

    display::Camera p;
    p.eye = {0, 0, 600};
    const double sep = 65;
    for (double px : {0.0, 37.0, 99.0}) {
        const Ray left = stereoRay(p, sep, 0, 100, 80, px, 20);
        const Ray right = stereoRay(p, sep, 1, 100, 80, px, 20);
        EXPECT_NEAR(left.origin.x, -32.5, 1e-12);
        EXPECT_NEAR(right.origin.x, 32.5, 1e-12);
        // Both meet the centre ray on the focal plane z = 0 (look-at distance 600).
        const Ray mid = pinholeRay(p, 100, 80, px, 20);
        const Vec3 q = mid.origin + mid.dir * (-600 / mid.dir.z);
        const Vec3 ql = left.origin + left.dir * (-600 / left.dir.z);
        const Vec3 qr = right.origin + right.dir * (-600 / right.dir.z);
        EXPECT_NEAR(length(q - ql), 0, 1e-9);
        EXPECT_NEAR(length(q - qr), 0, 1e-9);
    }
}

TEST(RayGeneration, McopRaysAgreeWithAgus2008Projection) {
    const auto d = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    const auto& lf = d.lightField;
    for (int p : {0, 13, 48, 95})
        for (auto [px, py] : {std::pair{0.0, 0.0}, {160.0, 120.0}, {319.0, 17.0}, {42.0, 239.0}}) {
            const Ray ray = projectorRay(lf, p, px, py);
            const double hx = 2 * (px + 0.5) / lf.projectorWidth - 1;
            const double hy = 1 - 2 * (py + 0.5) / lf.projectorHeight;
            // Every point of the ray, in front of and behind the screen, projects (eq. 1, 2)
            // back onto the pixel it came from.
            for (double t : {-300.0, -80.0, 0.0, 35.0, 150.0}) {
                const Vec3 pt = ray.origin + ray.dir * t;
                const McopProjection m = mcopProject(lf, p, pt);
                EXPECT_NEAR(m.hx, hx, 1e-9) << p << " " << px << " t=" << t;
                EXPECT_NEAR(m.hy, hy, 1e-9) << p << " " << py << " t=" << t;
                EXPECT_NEAR(m.hz, -pt.z / lf.viewerDistanceMm, 1e-12);
            }
            // Horizontally the line passes through the emitter, vertically through the viewer.
            const Vec3 e = lf.projectors[std::size_t(p)].emitter;
            const Vec3 atEmitter = ray.origin + ray.dir * ((e.z - ray.origin.z) / ray.dir.z);
            EXPECT_NEAR(atEmitter.x, e.x, 1e-9);
            const double tv = (lf.viewerDistanceMm - ray.origin.z) / ray.dir.z;
            EXPECT_NEAR((ray.origin + ray.dir * tv).y, lf.viewerHeightMm, 1e-9);
            EXPECT_TRUE(std::isinf(ray.tMin));
        }
}

TEST(RayGeneration, LenticularViewSlots) {
    const auto d = display::loadDisplay(kConfig / "displays/lenticular-9view.json");
    const auto& l = d.lenticular;
    // Walking subpixels across the panel, the view index steps through 0..8 under each lens
    // and restarts at each lens boundary; one lens covers pitch / (dp / 3) subpixels.
    std::set<int> seen;
    int wraps = 0, prev = -1;
    const int subpixels = 3 * 200;
    for (int s = 0; s < subpixels; ++s) {
        const int v = lenticularViewIndex(l, s / 3, 0, s % 3);
        ASSERT_GE(v, 0);
        ASSERT_LT(v, 9);
        seen.insert(v);
        if (prev >= 0 && v < prev) ++wraps;
        if (prev >= 0 && v >= prev) {
            EXPECT_LE(v - prev, 1);
        }
        prev = v;
    }
    EXPECT_EQ(seen.size(), 9u);
    const double lensesCrossed = 200 * l.pixelPitchMm / l.lensPitchMm;
    EXPECT_NEAR(wraps, std::floor(lensesCrossed), 1);
    // Subpixels of one pixel can belong to different views (per-subpixel indexing).
    bool split = false;
    for (int x = 0; x < 50 && !split; ++x)
        split = lenticularViewIndex(l, x, 0, 0) != lenticularViewIndex(l, x, 0, 2);
    EXPECT_TRUE(split);
    // Cameras: dV = dp * dis / gap apart, the middle view on the axis.
    EXPECT_NEAR(lenticularCameraX(l, 4), 0, 1e-12);
    EXPECT_NEAR(lenticularCameraX(l, 3) - lenticularCameraX(l, 4),
                l.pixelPitchMm * l.viewingDistanceMm / l.gapMm, 1e-12);
    // Each subpixel's ray leaves its view's camera and crosses the panel at that subpixel.
    const int x = 1000, y = 300, s = 1;
    const Ray r = lenticularRay(l, x, y, s);
    EXPECT_NEAR(r.origin.x, lenticularCameraX(l, lenticularViewIndex(l, x, y, s)), 1e-12);
    const Vec3 onPanel = r.origin + r.dir * (-r.origin.z / r.dir.z);
    EXPECT_NEAR(onPanel.x, (x + 0.5) * l.pixelPitchMm - 0.5 * l.width * l.pixelPitchMm, 1e-9);
    EXPECT_NEAR(onPanel.y, 0.5 * l.height * l.pixelPitchMm - (y + 0.5) * l.pixelPitchMm, 1e-9);
}

TEST(RayGeneration, QuiltViews) {
    const auto d = display::loadDisplay(kConfig / "displays/quilt-45.json");
    const auto& q = d.quilt;
    int x0, y0;
    quiltTileOrigin(q, 0, x0, y0);
    EXPECT_EQ(x0, 0);
    EXPECT_EQ(y0, (q.rows - 1) * q.viewHeight);  // bottom left
    quiltTileOrigin(q, q.views - 1, x0, y0);
    EXPECT_EQ(y0, 0);  // 45 = 5 x 9: the last view is top right
    EXPECT_EQ(x0, (q.columns - 1) * q.viewWidth);
    // The outer cameras span the view cone; the middle view looks straight on.
    const Ray first = quiltRay(q, 0, q.viewWidth / 2.0 - 0.5, q.viewHeight / 2.0 - 0.5);
    const Ray last = quiltRay(q, q.views - 1, q.viewWidth / 2.0 - 0.5, q.viewHeight / 2.0 - 0.5);
    EXPECT_NEAR(angleDeg(-first.dir, -last.dir), q.viewConeDeg, 1e-9);
    EXPECT_LT(first.origin.x, 0);
    const Ray mid = quiltRay(q, q.views / 2, q.viewWidth / 2.0 - 0.5, q.viewHeight / 2.0 - 0.5);
    EXPECT_NEAR(angleDeg(mid.dir, {0, 0, -1}), 0, 1e-9);
}

TEST(LevelOfDetail, Agus2008Equations3And5) {
    const auto d = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    const auto& lf = d.lightField;
    EXPECT_DOUBLE_EQ(lightFieldVoxelSizeMm(lf, 0), 1.25);
    EXPECT_NEAR(lightFieldVoxelSizeMm(lf, 100), 1.25 + 200 * std::tan(0.4 * kDeg), 1e-12);
    EXPECT_DOUBLE_EQ(lightFieldVoxelSizeMm(lf, -100), lightFieldVoxelSizeMm(lf, 100));
    // Eq. 5 against a brute-force search for the coarsest level whose voxel fits in s.
    for (double s = 0.1; s < 40; s *= 1.37)
        for (double v0 : {0.3, 0.5, 0.98, 1.25}) {
            int expected = 0;
            for (int l = 0; l <= 6; ++l)
                if (v0 * std::pow(2, l) <= s) expected = l;
            EXPECT_EQ(lodLevel(s, v0, 6), expected) << s << " " << v0;
        }
    EXPECT_EQ(lodLevel(1000, 0.5, 4), 4);
    EXPECT_EQ(lodLevel(4, 1, 6, -1), 1);
    EXPECT_EQ(lodLevel(0, 1, 6), 0);
    display::Camera c;  // 30 degrees
    EXPECT_NEAR(pinholeFootprintMm(c, 256, 1000), 2000 * std::tan(15 * kDeg) / 256, 1e-12);
}

TEST(LevelOfDetail, DisplayResolutionPerDisplay) {
    const auto lf = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    for (double z : {-80.0, 0.0, 35.0})
        EXPECT_DOUBLE_EQ(displayResolutionMm(lf, nullptr, {12, -5, z}),
                         lightFieldVoxelSizeMm(lf.lightField, z));

    const auto mono = display::loadDisplay(kConfig / "displays/mono-256.json");
    const display::Camera c = *display::parseSceneText(kContractScene, "contract").camera;
    // 464 mm in front of the eye (off-axis points count by their depth along the axis).
    EXPECT_NEAR(displayResolutionMm(mono, &c, {90, 30, 64}),
                2 * 464 * std::tan(10 * kDeg) / 256, 1e-12);
    EXPECT_THROW(displayResolutionMm(mono, nullptr, {0, 0, 0}), std::invalid_argument);

    // One lens per view sample at the panel; twice that at the depth of the viewer's double.
    const auto len = display::loadDisplay(kConfig / "displays/lenticular-9view.json");
    EXPECT_DOUBLE_EQ(displayResolutionMm(len, nullptr, {0, 0, 0}), 0.991);
    EXPECT_DOUBLE_EQ(displayResolutionMm(len, nullptr, {0, 0, -500}), 2 * 0.991);
    const auto quilt = display::loadDisplay(kConfig / "displays/quilt-45.json");
    EXPECT_DOUBLE_EQ(displayResolutionMm(quilt, nullptr, {0, 0, 0}),
                     quilt.quilt.screenWidthMm / quilt.quilt.viewWidth);
}
