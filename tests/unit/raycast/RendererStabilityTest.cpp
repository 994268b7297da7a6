/// @brief Where ray casters fail: camera inside the volume, exactly axis-parallel rays through
/// voxel centres, a one-slice volume, zero gradients, huge steps, opacity correction.
#include "AnalyticVolume.h"

#include "lightbox/raycast/RayGeneration.h"
#include "lightbox/raycast/TransferFunction.h"

#include <gtest/gtest.h>

using namespace lightbox;
using namespace lightbox::raycast;
using raycast::test::Gaussian;
using raycast::test::rotation;

namespace {

DenseVolume constantVolume(brick::Index3 dims, brick::Vec3d spacing, float value) {
    DenseVolume v;
    v.geometry.dims = dims;
    v.geometry.spacing = spacing;
    v.values.assign(std::size_t(dims[0] * dims[1] * dims[2]), value);
    return v;
}

void expectFinite(const RayResult& r) {
    EXPECT_TRUE(std::isfinite(r.value));
    EXPECT_TRUE(std::isfinite(r.depth));
    EXPECT_TRUE(std::isfinite(r.color.r) && std::isfinite(r.color.g) &&
                std::isfinite(r.color.b) && std::isfinite(r.color.a));
}

}  // namespace

TEST(RendererStability, CameraInsideTheVolume) {
    // Eye at a Gaussian's centre: X-ray is the half-line integral from the eye (erfc form).
    const Vec3 centre{5, -7, 12};
    const Gaussian g(centre, {10, 8, 12}, rotation({1, 0, 1}, 30), 2.0);
    const auto pv = test::placeVolume({120, 120, 110}, {0.8, 0.8, 1.0}, rotation({0, 1, 0}, 10),
                                      {0, 0, 0}, rotation({0, 0, 1}, 25), centre,
                                      [&](Vec3 p) { return g(p); });
    display::Scene scene;
    scene.mode = display::RenderMode::Xray;
    scene.model = pv.model;
    scene.quality.stepVoxels = 0.25;
    const RenderSetup s = makeRenderSetup(scene, pv.volume.geometry, {}, nullptr);
    display::Camera cam;
    cam.eye = centre;
    cam.lookAt = centre + Vec3{0.3, 0.2, 1};
    cam.fovYDeg = 90;
    double worst = 0;
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) {
            const Ray ray = pinholeRay(cam, 32, 32, x, y);
            const RayResult r = traceRay(s, pv.volume, ray);
            expectFinite(r);
            const double exact = g.lineIntegral(ray.origin, ray.dir, 0, kInfinity);
            worst = std::max(worst, std::abs(r.value - exact) / exact);
        }
    EXPECT_LT(worst, 0.01);
}

TEST(RendererStability, AxisParallelRaysThroughOneSliceVolume) {
    // One slice, 2.5 mm thick, value i + 2j: each ray along z through a voxel centre (and so
    // through the exact planes where trilinear weights switch) integrates value * 2.5 mm.
    DenseVolume v = constantVolume({16, 12, 1}, {1, 1, 2.5}, 0);
    for (int j = 0; j < 12; ++j)
        for (int i = 0; i < 16; ++i) v.values[std::size_t(j * 16 + i)] = float(i + 2 * j);
    display::Scene scene;
    scene.mode = display::RenderMode::Xray;
    const RenderSetup s = makeRenderSetup(scene, v.geometry, {}, nullptr);
    for (int j = 0; j < 12; ++j)
        for (int i = 0; i < 16; ++i)
            for (Vec3 dir : {Vec3{0, 0, 1}, Vec3{0, 0, -1}}) {
                const Ray ray{{double(i), double(j), -50 * dir.z}, dir, 0, kInfinity};
                const RayResult r = traceRay(s, v, ray);
                EXPECT_NEAR(r.value, (i + 2 * j) * 2.5, 1e-9);
            }
    // A ray along x lying exactly in the volume's face plane y = -0.5 still integrates the
    // clamped edge row: the box is inclusive and nothing divides 0 by 0.
    const Ray face{{-10, -0.5, 0}, {1, 0, 0}, 0, kInfinity};
    const RayResult r = traceRay(s, v, face);
    expectFinite(r);
    double row = 0;
    for (int i = 0; i < 16; ++i) row += i;
    EXPECT_NEAR(r.value, row, 1e-9);
}

TEST(RendererStability, DvrOpacityCorrectionAndZeroGradients) {
    // A homogeneous box: zero gradients everywhere (unshaded colour, no NaN normal), and with
    // opacity correction the result depends on the path length only, not on the step:
    // alpha_total = 1 - (1 - a)^(L / voxel).
    const DenseVolume v = constantVolume({40, 30, 20}, {0.5, 0.5, 0.5}, 100);
    display::Scene scene;
    scene.mode = display::RenderMode::Dvr;
    scene.quality.earlyTermination = 1.0;
    const double a = 0.05;
    const TransferFunction tf({{0, {0.2, 0.4, 0.6, a}}, {200, {0.2, 0.4, 0.6, a}}});
    const double length = 40 * 0.5;  // along x through the box
    const double expected = 1 - std::pow(1 - a, length / 0.5);
    for (double step : {0.1, 0.5, 0.77, 3.0, 1e6}) {
        scene.quality.stepVoxels = step;
        const RenderSetup s = makeRenderSetup(scene, v.geometry, tf, nullptr);
        const RayResult r = traceRay(s, v, {{-100, 7.3, 4.1}, {1, 0, 0}, 0, kInfinity});
        expectFinite(r);
        EXPECT_NEAR(r.color.a, expected, 1e-12) << step;
        EXPECT_NEAR(r.color.g, 0.4 * expected, 1e-12) << step;
    }
}

TEST(RendererStability, HugeStepsAndEveryModeStayFinite) {
    const Gaussian g({0, 0, 0}, {6, 6, 6}, rotation({0, 0, 1}, 0), 500);
    const auto pv = test::placeVolume({33, 17, 9}, {1, 1, 1}, rotation({0, 0, 1}, 0), {0, 0, 0},
                                      rotation({0, 0, 1}, 0), {0, 0, 0},
                                      [&](Vec3 p) { return g(p); });
    const TransferFunction tf({{0, {0, 0, 0, 0}}, {250, {1, 1, 1, 0}}, {250, {1, 0, 0, 1}},
                               {500, {1, 1, 0, 1}}});
    for (auto mode : {display::RenderMode::Xray, display::RenderMode::Mip,
                      display::RenderMode::Dvr, display::RenderMode::Iso,
                      display::RenderMode::Labels})
        for (double step : {1e-3 * 1000, 50.0, 1e9}) {
            display::Scene scene;
            scene.mode = mode;
            scene.quality.stepVoxels = step;
            scene.iso.value = 250;
            const RenderSetup s = makeRenderSetup(scene, pv.volume.geometry, tf, nullptr);
            display::Camera cam;
            cam.eye = {0, 0, 0};  // inside the volume
            cam.lookAt = {1, 0, 0};
            for (int y = 0; y < 8; ++y)
                for (int x = 0; x < 8; ++x) expectFinite(traceRay(s, pv.volume,
                                                                  pinholeRay(cam, 8, 8, x, y)));
            // Exactly along each axis from outside, and grazing the box's top face.
            for (const Ray& ray : {Ray{{-50, 0, 0}, {1, 0, 0}}, Ray{{0, -50, 0}, {0, 1, 0}},
                                   Ray{{0, 0, 50}, {0, 0, -1}}, Ray{{-50, 0, 4.5}, {1, 0, 0}}})
                expectFinite(traceRay(s, pv.volume, ray));
        }
}

TEST(RendererStability, ClipPlanesAndLightFieldDepthRange) {
    // A constant slab seen along z: clipping at z >= 0 halves the X-ray integral exactly.
    const DenseVolume v = constantVolume({10, 10, 40}, {1, 1, 1}, 3);
    display::Scene scene;
    scene.mode = display::RenderMode::Xray;
    scene.model = test::translation({-4.5, -4.5, -19.5});  // centred on the world origin
    const Ray ray{{0.2, 0.1, 100}, {0, 0, -1}, 0, kInfinity};
    EXPECT_NEAR(traceRay(makeRenderSetup(scene, v.geometry, {}, nullptr), v, ray).value, 120,
                1e-9);
    scene.clipPlanes.push_back({{0, 0, 1}, 0});
    EXPECT_NEAR(traceRay(makeRenderSetup(scene, v.geometry, {}, nullptr), v, ray).value, 60,
                1e-9);
    // The light field's depth range (|z| <= 10 here) clips too.
    scene.clipPlanes.clear();
    display::DisplayModel lf;
    lf.kind = display::DisplayKind::LightField;
    lf.lightField.depthRangeMm = 10;
    EXPECT_NEAR(traceRay(makeRenderSetup(scene, v.geometry, {}, &lf), v, ray).value, 60, 1e-9);
}

TEST(RendererStability, LabelsAreNearestNeighbour) {
    DenseVolume v = constantVolume({4, 1, 1}, {1, 1, 1}, 0);
    v.labels = {0, 2, 2, 5};
    display::Scene scene;
    scene.mode = display::RenderMode::Labels;
    scene.labels = {{2, {0, 1, 0, 1}, true}, {5, {1, 0, 0, 1}, true}};
    scene.quality.earlyTermination = 0.999;
    RenderSetup s = makeRenderSetup(scene, v.geometry, {}, nullptr);
    // From the +x side the first label met is 5 (cell [2.5, 3.5]), fully opaque: pure red.
    RayResult r = traceRay(s, v, {{10, 0, 0}, {-1, 0, 0}, 0, kInfinity});
    EXPECT_NEAR(r.color.r, 1, 1e-9);
    EXPECT_NEAR(r.color.g, 0, 1e-9);
    EXPECT_NEAR(r.depth, 6.5 + 0.25, 0.26);  // first sample inside the cell x in [2.5, 3.5]
    // Hiding label 5 reveals label 2 (green).
    scene.labels[1].visible = false;
    s = makeRenderSetup(scene, v.geometry, {}, nullptr);
    r = traceRay(s, v, {{10, 0, 0}, {-1, 0, 0}, 0, kInfinity});
    EXPECT_NEAR(r.color.g, 1, 1e-9);
    EXPECT_NEAR(r.color.r, 0, 1e-9);
}

TEST(RendererStability, EveryShippedDisplayInEveryModeRendersFiniteImages) {
    const std::filesystem::path config(LIGHTBOX_CONFIG_DIR);
    // A CT-like volume: air around a soft-tissue ball with a bone shell and a label inside.
    DenseVolume v;
    v.geometry.dims = {24, 22, 20};
    v.geometry.spacing = {2, 2, 2.5};
    v.geometry.origin = {-23, -21, -23.75};
    for (int k = 0; k < 20; ++k)
        for (int j = 0; j < 22; ++j)
            for (int i = 0; i < 24; ++i) {
                const double r = std::hypot(i - 11.5, j - 10.5, (k - 9.5) * 1.25);
                v.values.push_back(r < 7 ? 40.f : (r < 9 ? 900.f : -1000.f));
                v.labels.push_back(r < 4 ? 1 : 0);
            }
    display::Camera cam;
    cam.eye = {0, 0, 300};
    // The endoscope display takes only an endoscope camera: a wide angled scope with barrel
    // distortion, its tip outside the volume.
    display::Camera scope = cam;
    scope.type = display::CameraType::Endoscope;
    scope.eye = {0, -20, 60};
    scope.fovDeg = 140;
    scope.viewAngleDeg = 30;
    scope.distortion = {-0.2, 0.02};
    const TransferFunction tf = loadPreset(config / "presets", "ct-bone");
    int images = 0;
    for (const auto& e : std::filesystem::directory_iterator(config / "displays")) {
        display::DisplayModel d = display::loadDisplay(e.path());
        // Shrink the images (the ray models do not depend on their size).
        d.mono.width = d.mono.height = 16;
        d.stereo.width = d.stereo.height = 16;
        d.lightField.projectorWidth = 32;
        d.lightField.projectorHeight = 24;
        d.lenticular.width = 48;
        d.lenticular.height = 27;
        d.quilt.viewWidth = 16;
        d.quilt.viewHeight = 9;
        d.endoscope.width = d.endoscope.height = 16;
        const display::Camera* camera =
            d.kind == display::DisplayKind::Endoscope ? &scope : &cam;
        for (auto mode : {display::RenderMode::Xray, display::RenderMode::Mip,
                          display::RenderMode::Dvr, display::RenderMode::Iso,
                          display::RenderMode::Labels, display::RenderMode::Endoscopy}) {
            display::Scene scene;
            scene.mode = mode;
            scene.labels = {{1, {1, 0, 0, 0.5}, true}};
            const RenderSetup s = makeRenderSetup(scene, v.geometry, tf, &d);
            for (int image : {0, d.imageCount() - 1}) {
                const RenderedImage img = renderImage(s, v, d, camera, image, 2);
                int hits = 0;
                for (const RayResult& r : img.pixels) {
                    expectFinite(r);
                    EXPECT_GE(r.color.a, 0);
                    EXPECT_LE(r.color.a, 1 + 1e-12);
                    hits += r.hit;
                }
                EXPECT_GT(hits, 0) << e.path() << " mode " << int(mode);
                ++images;
            }
        }
    }
    EXPECT_GE(images, 6 * 6 * 2);
}

TEST(OpacityModulation, BoundaryEnhancementAndViewDependentTransparencyClosedForm) {
    // f = 10 x (mm): the gradient is 10 units/mm along x everywhere away from the x faces. A
    // ray in the xy plane at angle theta from y sees |n . v| = sin(theta) at every sample, so
    // alpha0' = a * factor and total opacity = 1 - (1 - alpha0')^(L / voxel), L = 120 / cos.
    DenseVolume v;
    v.geometry.dims = {120, 120, 8};
    for (int k = 0; k < 8; ++k)
        for (int j = 0; j < 120; ++j)
            for (int i = 0; i < 120; ++i) v.values.push_back(float(10 * i));
    const double a = 0.02;
    const TransferFunction tf({{0, {0.5, 0.5, 0.5, a}}, {2000, {0.5, 0.5, 0.5, a}}});
    const double theta = 30 * M_PI / 180;
    const Vec3 d{std::sin(theta), std::cos(theta), 0};
    const Ray ray{Vec3{20, -0.5, 3.5} - d * 10, d, 0, kInfinity};
    const double length = 120 / std::cos(theta);

    auto opacity = [&](const display::Scene& scene) {
        const RenderSetup s = makeRenderSetup(scene, v.geometry, tf, nullptr);
        return traceRay(s, v, ray).color.a;
    };
    auto expected = [&](double factor) { return 1 - std::pow(1 - a * factor, length); };
    display::Scene scene;
    scene.mode = display::RenderMode::Dvr;
    scene.quality.earlyTermination = 1;
    scene.quality.stepVoxels = 0.37;
    EXPECT_NEAR(opacity(scene), expected(1), 1e-9);

    display::Scene boundary = scene;
    boundary.boundaryEnhancement = {true, 0.5, 3.0, 2.0, 20.0};  // x = 10 / 20
    EXPECT_NEAR(opacity(boundary), expected(0.5 + 3.0 * 0.25), 1e-9);

    display::Scene view = scene;
    view.viewDependentTransparency = {true, 0.2, 1.5, 3.0, 100};
    EXPECT_NEAR(opacity(view), expected(0.2 + 1.5 * std::pow(1 - std::sin(theta), 3)), 1e-9);

    display::Scene both = boundary;
    both.viewDependentTransparency = view.viewDependentTransparency;
    EXPECT_NEAR(opacity(both), expected((0.5 + 3.0 * 0.25) *
                                        (0.2 + 1.5 * std::pow(1 - std::sin(theta), 3))),
                1e-9);
    // Parsed from JSON with the same numbers.
    const display::Scene parsed = display::parseSceneText(
        R"({"boundary_enhancement": {"kc": 0.5, "ks": 2, "ke": 2, "gradient_scale": 20}})", "s");
    EXPECT_TRUE(parsed.boundaryEnhancement.enabled);
    EXPECT_DOUBLE_EQ(parsed.boundaryEnhancement.gradientScale, 20);
    EXPECT_FALSE(parsed.viewDependentTransparency.enabled);
}
