/// @brief The reference renderer against closed forms, for pinhole views and MCOP projector
/// rays: X-ray of anisotropic Gaussians, MIP of one Gaussian, iso depth of a sphere.
#include "AnalyticVolume.h"

#include "lightbox/display/Scene.h"
#include "lightbox/raycast/RayGeneration.h"

#include <gtest/gtest.h>

#include <memory>

using namespace lightbox;
using namespace lightbox::raycast;
using raycast::test::Gaussian;
using raycast::test::rotation;

namespace {

const std::filesystem::path kConfig(LIGHTBOX_CONFIG_DIR);

// Named tolerances (the issue's criteria and what trilinear level-0 sampling allows).
constexpr double kXrayRelativeError = 0.01;   // on pixels above 5% of the image maximum
constexpr double kMipRelativeError = 0.01;
constexpr double kIsoDepthErrorMm = 0.05;
constexpr double kSignificantFraction = 0.05;

// The contract scene's camera: the volume is centred on its look-at point.
const char* kContractScene =
    R"({"mode":"xray", "camera":{"type":"pinhole","eye":[64,64,-400],"look_at":[64,64,64],)"
    R"("up":[0,-1,0],"fov_y_deg":20}, "model":{"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}})";

// 144x136x120 voxels of 0.7x0.8x0.9 mm (about 100x109x108 mm), axes rotated in patient space
// and the whole volume rotated again by the model: no ray is aligned with the voxel grid.
test::PlacedVolume placed(Vec3 worldCentre, const std::function<double(Vec3)>& f) {
    return test::placeVolume({144, 136, 120}, {0.7, 0.8, 0.9}, rotation({0, 0, 1}, 20),
                             {10, -20, 35}, rotation({1, 0.3, 0}, 15), worldCentre, f);
}

struct Case {
    display::DisplayModel displayModel;
    std::optional<display::Camera> camera;
    std::vector<int> images;
    Vec3 centre;
};

Case pinholeCase() {
    Case c;
    c.displayModel = display::loadDisplay(kConfig / "displays/mono-256.json");
    // 128x128 keeps the test quick; the ray maths does not depend on the size.
    c.displayModel.mono.width = c.displayModel.mono.height = 128;
    c.camera = display::parseSceneText(kContractScene, "contract").camera;
    c.images = {0};
    c.centre = {64, 64, 64};
    return c;
}

Case lightFieldCase() {
    Case c;
    c.displayModel = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    c.images = {0, 47, 95};  // both ends of the projector array and the middle
    c.centre = {0, 0, 0};    // floating at the screen, inside the depth range
    return c;
}

Case orthographicCase() {
    Case c = pinholeCase();
    c.camera->type = display::CameraType::Orthographic;
    c.camera->heightMm = 130;
    return c;
}

Case stereoCase() {
    Case c = pinholeCase();
    c.displayModel = display::loadDisplay(kConfig / "displays/stereo-1080p.json");
    c.displayModel.stereo.width = 128;
    c.displayModel.stereo.height = 96;
    c.images = {0, 1};
    return c;
}

Case quiltCase() {
    Case c;
    c.displayModel = display::loadDisplay(kConfig / "displays/quilt-45.json");
    c.displayModel.quilt.viewWidth = 160;
    c.displayModel.quilt.viewHeight = 90;
    c.images = {0, 22, 44};
    c.centre = {0, 0, 0};
    return c;
}

Case lenticularCase() {
    Case c;
    c.displayModel = display::loadDisplay(kConfig / "displays/lenticular-9view.json");
    // A 320x180 crop of the panel (same optics); every subpixel still gets its own view.
    c.displayModel.lenticular.width = 320;
    c.displayModel.lenticular.height = 180;
    c.images = {0};
    c.centre = {0, 0, 0};
    return c;
}

display::Scene sceneFor(display::RenderMode mode, const test::PlacedVolume& v) {
    display::Scene s;
    s.mode = mode;
    s.model = v.model;
    s.quality.stepVoxels = 0.25;
    return s;
}

// Runs check(ray, result) for every pixel of the case's images; returns the pixel count.
template <typename Check>
void forEachPixel(const Case& c, const RenderSetup& setup, const DenseVolume& v, Check check) {
    const display::Camera* cam = c.camera ? &*c.camera : nullptr;
    for (int image : c.images) {
        const RenderedImage img = renderImage(setup, v, c.displayModel, cam, image);
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x)
                check(displayRay(c.displayModel, cam, image, x, y), img.at(x, y));
    }
}

void checkXray(const Case& c) {
    const display::Mat4 r1 = rotation({1, 2, 3}, 35), r2 = rotation({-2, 1, 0.5}, 70);
    const std::vector<Gaussian> blobs = {
        Gaussian(c.centre, {13, 9, 11}, r1, 1.0),
        Gaussian(c.centre + Vec3{14, -8, 6}, {8, 10, 8}, r2, 0.7),
        Gaussian(c.centre + Vec3{-12, 10, -10}, {9, 8, 12}, r1, 1.3),
    };
    auto field = [&](Vec3 p) {
        double s = 0;
        for (const auto& g : blobs) s += g(p);
        return s;
    };
    const auto pv = placed(c.centre, field);
    const RenderSetup setup =
        makeRenderSetup(sceneFor(display::RenderMode::Xray, pv), pv.volume.geometry, {},
                        &c.displayModel);
    std::vector<std::pair<double, double>> pairs;  // (analytic, rendered)
    double maxAnalytic = 0;
    forEachPixel(c, setup, pv.volume, [&](const Ray& ray, const RayResult& r) {
        double exact = 0;
        for (const auto& g : blobs)
            exact += g.lineIntegral(ray.origin, ray.dir, ray.tMin, ray.tMax);
        ASSERT_TRUE(std::isfinite(r.value));
        maxAnalytic = std::max(maxAnalytic, exact);
        pairs.emplace_back(exact, r.value);
    });
    int significant = 0;
    double worst = 0;
    for (const auto& [exact, got] : pairs) {
        if (exact < kSignificantFraction * maxAnalytic) continue;
        ++significant;
        worst = std::max(worst, std::abs(got - exact) / exact);
    }
    EXPECT_GT(significant, 500);
    EXPECT_LT(worst, kXrayRelativeError) << significant << " pixels checked";
    std::printf("x-ray: %d pixels above 5%% of max %.3f, worst relative error %.5f\n",
                significant, maxAnalytic, worst);
}

void checkMip(const Case& c) {
    const Gaussian g(c.centre + Vec3{4, -3, 5}, {12, 10, 14}, rotation({1, 1, 0}, 40), 1000);
    const auto pv = placed(c.centre, [&](Vec3 p) { return g(p); });
    const RenderSetup setup =
        makeRenderSetup(sceneFor(display::RenderMode::Mip, pv), pv.volume.geometry, {},
                        &c.displayModel);
    int significant = 0;
    double worst = 0;
    forEachPixel(c, setup, pv.volume, [&](const Ray& ray, const RayResult& r) {
        if (!r.hit) return;
        const double exact = g.maxAlong(ray.origin, ray.dir, ray.tMin, ray.tMax);
        if (exact < kSignificantFraction * g.amp) return;
        ++significant;
        worst = std::max(worst, std::abs(r.value - exact) / exact);
    });
    EXPECT_GT(significant, 500);
    EXPECT_LT(worst, kMipRelativeError);
    std::printf("mip: %d pixels, worst relative error %.5f\n", significant, worst);
}

void checkIso(const Case& c) {
    const Vec3 sc = c.centre + Vec3{3, -2, 4};
    const double radius = 32;
    const auto pv = placed(c.centre, [&](Vec3 p) { return 100 - length(p - sc); });
    display::Scene scene = sceneFor(display::RenderMode::Iso, pv);
    scene.iso.value = 100 - radius;  // the field rises inwards: the surface is the sphere
    const RenderSetup setup = makeRenderSetup(scene, pv.volume.geometry, {}, &c.displayModel);
    int checked = 0, misses = 0;
    double worst = 0;
    forEachPixel(c, setup, pv.volume, [&](const Ray& ray, const RayResult& r) {
        // Ray/sphere: t^2 + 2 b t + cc = 0 for a unit direction.
        const Vec3 oc = ray.origin - sc;
        const double b = dot(oc, ray.dir), cc = dot(oc, oc) - radius * radius;
        const double disc = b * b - cc;
        if (disc < 0) {
            // A clear miss (the ray passes 1 mm or more outside) must not hit.
            if (dot(oc, oc) - b * b > (radius + 1) * (radius + 1) && r.hit) ++misses;
            return;
        }
        const double tHit = -b - std::sqrt(disc);
        const Vec3 normal = normalize(ray.origin + ray.dir * tHit - sc);
        if (std::abs(dot(normal, ray.dir)) < 0.3) return;  // near-tangent: depth ill-posed
        ++checked;
        if (!r.hit) {
            ADD_FAILURE() << "missed the sphere at t = " << tHit;
            return;
        }
        worst = std::max(worst, std::abs(r.depth - tHit));
    });
    EXPECT_EQ(misses, 0);
    EXPECT_GT(checked, 500);
    EXPECT_LT(worst, kIsoDepthErrorMm);
    std::printf("iso: %d pixels, worst depth error %.5f mm\n", checked, worst);
}

}  // namespace

TEST(AnalyticRender, XrayOfGaussiansPinhole) { checkXray(pinholeCase()); }
TEST(AnalyticRender, XrayOfGaussiansMcopProjectors) { checkXray(lightFieldCase()); }
TEST(AnalyticRender, XrayOfGaussiansOrthographic) { checkXray(orthographicCase()); }
TEST(AnalyticRender, XrayOfGaussiansStereoPair) { checkXray(stereoCase()); }
TEST(AnalyticRender, XrayOfGaussiansQuiltViews) { checkXray(quiltCase()); }
TEST(AnalyticRender, XrayOfGaussiansLenticularSubpixels) { checkXray(lenticularCase()); }
TEST(AnalyticRender, MipOfGaussianPinhole) { checkMip(pinholeCase()); }
TEST(AnalyticRender, MipOfGaussianMcopProjectors) { checkMip(lightFieldCase()); }
TEST(AnalyticRender, IsoSphereDepthPinhole) { checkIso(pinholeCase()); }
TEST(AnalyticRender, IsoSphereDepthMcopProjectors) { checkIso(lightFieldCase()); }
