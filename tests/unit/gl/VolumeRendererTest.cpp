/// @brief The GPU caster on llvmpipe against the CPU reference (every mode, every display
/// model), closed-form images, seams between bricks, and the cases where casters break.
#include "../raycast/AnalyticVolume.h"
#include "MemoryVolume.h"
#include "TestData.h"
#include "gl/GlError.h"
#include "gl/HeadlessEglPlatform.h"
#include "gl/VolumeRenderer.h"
#include "lightbox/raycast/PassComposition.h"
#include "lightbox/raycast/RayGeneration.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>

using namespace lightbox;
using namespace lightbox::raycast;
using display::RenderMode;
using raycast::test::Gaussian;
using raycast::test::rotation;

namespace {

const std::filesystem::path kConfig(LIGHTBOX_CONFIG_DIR);

// Named tolerances. The GPU samples in float with the hardware's fixed-point filter weights
// (llvmpipe: 8 bits of sub-texel weight); the reference is double precision.
constexpr double kXrayRelative = 0.005;    // GPU vs CPU, pixels above 5% of the maximum
constexpr double kAnalyticXrayRelative = 0.01;  // the closed-form criterion
constexpr double kMipRelative = 0.01;      // of the image's maximum
constexpr double kColourAbs = 0.02;        // DVR, iso, labels: per channel, premultiplied
constexpr double kIsoDepthMm = 0.1;
constexpr double kOutlierFraction = 0.01;  // silhouette pixels may flip hit/miss

struct Store {
    std::filesystem::path path;
    std::unique_ptr<brick::BrickStoreReader> reader;
    DenseVolume reference;  // level 0 with labels and gradients, for the CPU renderer
    display::Mat4 model;
};

/// A float32 store of the placed volume's values (and labels), bricks of `brickSize`.
Store makeStore(const std::string& name, const raycast::test::PlacedVolume& pv, int brickSize,
                const std::function<std::uint16_t(int, int, int)>& label = {}) {
    Store s;
    const auto dir = lightbox::test::scratchDir("gpu-" + name);
    s.path = dir / (name + ".lbx");
    volume::VolumeInfo info;
    info.geometry = pv.volume.geometry;
    info.scalarType = brick::ScalarType::Float32;
    info.sourceFormat = "memory";
    const auto& d = info.geometry.dims;
    lightbox::test::MemoryVolume vol(info, [&](int i, int j, int k) {
        return pv.volume.values[std::size_t((std::int64_t(k) * d[1] + j) * d[0] + i)];
    });
    octree::OctreeBuildOptions o;
    o.brickSize = brickSize;
    o.threads = 2;
    if (label) {
        lightbox::test::MemoryLabels labels(info.geometry, label,
                                            {{1, {"a", {255, 60, 40}}}, {2, {"b", {40, 90, 255}}}});
        octree::buildOctree(vol, &labels, s.path, o);
    } else {
        octree::buildOctree(vol, nullptr, s.path, o);
    }
    s.reader = std::make_unique<brick::BrickStoreReader>(s.path);
    s.reference = loadLevel0(*s.reader, bool(label), true);
    s.model = pv.model;
    return s;
}

raycast::test::PlacedVolume placed(brick::Index3 dims, Vec3 centre,
                                   const std::function<double(Vec3)>& f) {
    return raycast::test::placeVolume(dims, {0.9, 1.0, 1.2}, rotation({0, 0, 1}, 20),
                                      {10, -20, 35}, rotation({1, 0.3, 0}, 15), centre, f);
}

std::vector<Gaussian> blobsAt(Vec3 c) {
    const display::Mat4 r1 = rotation({1, 2, 3}, 35), r2 = rotation({-2, 1, 0.5}, 70);
    return {Gaussian(c, {9, 6, 8}, r1, 1000.0), Gaussian(c + Vec3{10, -6, 4}, {5, 7, 5}, r2, 700),
            Gaussian(c + Vec3{-9, 7, -7}, {6, 5, 8}, r1, 1300)};
}

/// Their sum as a world field.
std::function<double(Vec3)> blobField(std::vector<Gaussian> blobs) {
    return [blobs = std::move(blobs)](Vec3 p) {
        double s = 0;
        for (const auto& g : blobs) s += g(p);
        return s;
    };
}

struct View {
    std::string name;
    display::DisplayModel d;
    std::optional<display::Camera> camera;
    std::vector<int> images;
    Vec3 centre;
    double zoom = 1;  ///< world scale about the centre, so the volume fills the view
};

View pinholeView(int w = 96, int h = 80) {
    View v{"pinhole", display::loadDisplay(kConfig / "displays/mono-256.json"), {}, {0}, {64, 64, 64}};
    v.d.mono.width = w;
    v.d.mono.height = h;
    v.camera = display::Camera{};
    v.camera->eye = {64, 64, -400};
    v.camera->lookAt = {64, 64, 64};
    v.camera->up = {0, -1, 0};
    v.camera->fovYDeg = 12;
    return v;
}

std::vector<View> everyDisplay() {
    std::vector<View> out;
    out.push_back(pinholeView());
    View ortho = pinholeView();
    ortho.name = "orthographic";
    ortho.camera->type = display::CameraType::Orthographic;
    ortho.camera->heightMm = 90;
    out.push_back(ortho);
    View stereo{"stereo", display::loadDisplay(kConfig / "displays/stereo-1080p.json"),
                pinholeView().camera, {0, 1}, {64, 64, 64}};
    stereo.d.stereo.width = 96;
    stereo.d.stereo.height = 64;
    out.push_back(stereo);
    View lf{"light-field", display::loadDisplay(kConfig / "displays/holovizio-96.json"), {},
            {0, 47, 95}, {0, 0, 0}};
    lf.d.lightField.projectorWidth = 80;  // same optics, fewer pixels per projector
    lf.d.lightField.projectorHeight = 60;
    lf.zoom = 3.5;
    out.push_back(lf);
    View quilt{"quilt", display::loadDisplay(kConfig / "displays/quilt-45.json"), {}, {0, 22, 44},
               {0, 0, 0}};
    quilt.d.quilt.viewWidth = 96;
    quilt.d.quilt.viewHeight = 54;
    quilt.zoom = 1.6;
    out.push_back(quilt);
    View lent{"lenticular", display::loadDisplay(kConfig / "displays/lenticular-9view.json"), {},
              {0}, {0, 0, 0}};
    lent.d.lenticular.width = 120;
    lent.d.lenticular.height = 68;
    out.push_back(lent);
    return out;
}

display::Scene sceneFor(RenderMode mode, const display::Mat4& model) {
    display::Scene s;
    s.mode = mode;
    s.model = model;
    s.quality.stepVoxels = 0.5;
    s.quality.earlyTermination = 1.0;
    s.transferFunction.points = {{100, {1, 0.8, 0.6, 0}}, {400, {1, 0.6, 0.4, 0.08}},
                                 {900, {0.9, 0.9, 1.0, 0.3}}, {1400, {1, 1, 1, 0.6}}};
    s.iso.value = 500;
    return s;
}

class GpuRenderer : public ::testing::Test {
protected:
    static void SetUpTestSuite() { platform_ = std::make_unique<gl::HeadlessEglPlatform>(); }
    static void TearDownTestSuite() { platform_.reset(); }

    static std::vector<RenderedImage> gpu(const Store& s, const View& v,
                                          const display::Scene& scene, bool fullQuality = true,
                                          std::uint64_t budget = 256ull << 20,
                                          gl::RenderStats* stats = nullptr) {
        gl::VolumeRendererOptions o;
        o.fullQuality = fullQuality;
        o.poolBudgetBytes = budget;
        o.presetDir = kConfig / "presets";
        gl::VolumeRenderer r(*platform_, *s.reader, o);
        display::Scene sc = scene;
        if (v.camera) sc.camera = v.camera;
        auto images = r.render(v.d, sc, v.images);
        if (stats) *stats = r.stats();
        return images;
    }

    static std::vector<RenderedImage> cpu(const Store& s, const View& v,
                                          const display::Scene& scene) {
        TransferFunction tf = resolveTransferFunction(scene.transferFunction, kConfig / "presets");
        const RenderSetup setup = makeRenderSetup(scene, s.reference.geometry, tf, &v.d,
                                                  &s.reader->metadata().labels);
        std::vector<RenderedImage> out;
        for (int i : v.images)
            out.push_back(renderImage(setup, s.reference, v.d, v.camera ? &*v.camera : nullptr, i));
        return out;
    }

    /// A fresh full-quality render with or without empty-cell skipping (scene camera).
    static std::vector<RenderedImage> skipping(const Store& s, const View& v,
                                               const display::Scene& scene, bool skip,
                                               gl::RenderStats& stats) {
        gl::VolumeRendererOptions o;
        o.fullQuality = true;
        o.presetDir = kConfig / "presets";
        o.skipEmptyCells = skip;
        gl::VolumeRenderer r(*platform_, *s.reader, o);
        auto images = r.render(v.d, scene, v.images);
        stats = r.stats();
        return images;
    }

    static inline std::unique_ptr<gl::HeadlessEglPlatform> platform_;
};

/// Compares two renders pixel by pixel for a mode; returns the fraction of outliers.
double outlierFraction(RenderMode mode, const std::vector<RenderedImage>& a,
                       const std::vector<RenderedImage>& b, double* worst = nullptr) {
    double maxValue = 0;
    for (const auto& img : b)
        for (const auto& p : img.pixels) maxValue = std::max(maxValue, std::abs(p.value));
    std::size_t n = 0, bad = 0;
    double w = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
        for (std::size_t k = 0; k < a[i].pixels.size(); ++k) {
            const RayResult& g = a[i].pixels[k];
            const RayResult& c = b[i].pixels[k];
            EXPECT_TRUE(std::isfinite(g.value) && std::isfinite(g.color.r) &&
                        std::isfinite(g.color.a) && std::isfinite(g.depth));
            ++n;
            double err = 0;
            bool ok = true;
            switch (mode) {
            case RenderMode::Xray:
                if (c.value < 0.05 * maxValue) continue;
                err = std::abs(g.value - c.value) / c.value;
                ok = err < kXrayRelative;
                break;
            case RenderMode::Mip:
                err = std::abs(g.value - c.value) / maxValue;
                ok = err < kMipRelative;
                break;
            case RenderMode::Endoscopy:
                if (g.hit != c.hit) {
                    ok = false;
                    break;
                }
                if (!c.hit) {  // nothing hit, or no ray: depth -1 on both
                    ok = g.depth == c.depth;
                    break;
                }
                err = std::abs(g.depth - c.depth);
                ok = err < kIsoDepthMm && std::abs(g.color.r - c.color.r) < kColourAbs * 3;
                break;
            case RenderMode::Iso:
                if (g.hit != c.hit) {
                    ok = false;
                    break;
                }
                if (!c.hit) continue;
                err = std::abs(g.depth - c.depth);
                ok = err < kIsoDepthMm && std::abs(g.color.r - c.color.r) < kColourAbs * 3;
                break;
            default:
                err = std::max({std::abs(g.color.r - c.color.r), std::abs(g.color.g - c.color.g),
                                std::abs(g.color.b - c.color.b), std::abs(g.color.a - c.color.a)});
                ok = err < kColourAbs;
            }
            w = std::max(w, err);
            if (!ok) ++bad;
        }
    if (worst) *worst = w;
    return n ? double(bad) / double(n) : 1.0;
}

}  // namespace

TEST_F(GpuRenderer, MatchesTheCpuReferenceInEveryModeOnEveryDisplay) {
    for (const View& v : everyDisplay()) {
        const auto pv = placed({60, 52, 44}, v.centre, blobField(blobsAt(v.centre)));
        const Store s = makeStore("modes-" + v.name, pv, 16, [&](int i, int j, int k) {
            const double f = pv.volume.values[std::size_t((k * 52 + j) * 60 + i)];
            return std::uint16_t(f > 800 ? 2 : (f > 300 ? 1 : 0));
        });
        display::Mat4 zoom;
        for (int a = 0; a < 3; ++a) zoom.m[a * 5] = v.zoom;
        const display::Mat4 model = display::multiply(
            raycast::test::translation(v.centre),
            display::multiply(zoom, display::multiply(raycast::test::translation(-v.centre), s.model)));
        for (RenderMode mode : {RenderMode::Xray, RenderMode::Mip, RenderMode::Dvr,
                                RenderMode::Iso, RenderMode::Labels}) {
            const display::Scene scene = sceneFor(mode, model);
            display::Scene withCam = scene;
            if (v.camera) withCam.camera = v.camera;
            double worst = 0;
            const auto reference = cpu(s, v, withCam);
            // The comparison means something only where the reference shows the volume.
            std::size_t shown = 0, total = 0;
            for (const auto& img : reference)
                for (const auto& p : img.pixels) {
                    ++total;
                    shown += (mode == RenderMode::Iso ? p.hit : p.value > 0) ? 1 : 0;
                }
            EXPECT_GT(double(shown), 0.03 * double(total)) << v.name;
            const double f = outlierFraction(mode, gpu(s, v, scene), reference, &worst);
            EXPECT_LT(f, kOutlierFraction) << v.name << " " << display::renderModeName(mode)
                                           << " worst error " << worst;
            if (std::getenv("LIGHTBOX_TEST_VERBOSE"))
                std::printf("%s %s: shown %.2f outliers %.4f worst %.4g\n", v.name.c_str(),
                            std::string(display::renderModeName(mode)).c_str(),
                            double(shown) / double(total), f, worst);
        }
    }
}

TEST_F(GpuRenderer, EndoscopeRaysAndEndoscopyModeMatchTheCpuReference) {
    // A wide, distorted, angled scope outside the blobs and one whose tip sits inside a blob
    // (above the threshold where the rays start): rays from the per-pixel lens function, the
    // cone culling, and the first hit refined to the trilinear crossing, against the CPU
    // reference's exact cell walk.
    View v{"endoscope", {}, display::Camera{}, {0}, {64, 64, 64}};
    v.d.name = "endoscope-72";
    v.d.kind = display::DisplayKind::Endoscope;
    v.d.endoscope.width = v.d.endoscope.height = 72;
    v.camera->type = display::CameraType::Endoscope;
    v.camera->eye = {60, 70, 25};
    v.camera->lookAt = {64, 64, 64};
    v.camera->up = {0, -1, 0};
    v.camera->fovDeg = 120;
    v.camera->viewAngleDeg = 30;
    v.camera->distortion = {-0.15, 0.02};
    v.camera->nearMm = 2;
    const auto pv = placed({60, 52, 44}, v.centre, blobField(blobsAt(v.centre)));
    const Store s = makeStore("endoscope", pv, 16);
    // The scope axis such that the view, 30 degrees off it towards up (-y), meets the blobs'
    // centre.
    v.camera->lookAt = {64, 85, 64};
    for (RenderMode mode : {RenderMode::Mip, RenderMode::Dvr, RenderMode::Endoscopy}) {
        display::Scene scene = sceneFor(mode, s.model);
        scene.foreground.threshold = 300;
        display::Scene withCam = scene;
        withCam.camera = v.camera;
        const auto reference = cpu(s, v, withCam);
        std::size_t shown = 0, rays = 0;
        for (const auto& p : reference[0].pixels) {
            rays += p.depth != -1 || p.hit || p.value != 0;
            shown += (mode == RenderMode::Endoscopy ? p.hit : p.value > 0) ? 1 : 0;
        }
        EXPECT_GT(double(shown), 0.03 * 72 * 72) << display::renderModeName(mode);
        double worst = 0;
        const auto images = gpu(s, v, scene);
        const double f = outlierFraction(mode, images, reference, &worst);
        EXPECT_LT(f, kOutlierFraction) << display::renderModeName(mode) << " worst " << worst;
        if (std::getenv("LIGHTBOX_TEST_VERBOSE"))
            std::printf("endoscope %s: shown %zu of %zu rays, outliers %.4f worst %.4g\n",
                        std::string(display::renderModeName(mode)).c_str(), shown, rays, f, worst);
        // Outside the lens circle: no ray, black, depth -1, as the reference.
        const auto& corner = images[0].pixels[0];
        EXPECT_FALSE(corner.hit);
        EXPECT_EQ(corner.color.a, 0);
        EXPECT_EQ(corner.depth, -1) << display::renderModeName(mode);
    }
    // The tip inside the first blob: every ray hits where it starts (at the near clip).
    View inside = v;
    inside.camera->eye = blobsAt(v.centre)[0].centre;
    inside.camera->lookAt = inside.camera->eye + Vec3{0, 0, 50};
    display::Scene scene = sceneFor(RenderMode::Endoscopy, s.model);
    scene.foreground.threshold = 300;
    display::Scene withCam = scene;
    withCam.camera = inside.camera;
    const auto reference = cpu(s, inside, withCam);
    const auto images = gpu(s, inside, scene);
    double worst = 0;
    EXPECT_LT(outlierFraction(RenderMode::Endoscopy, images, reference, &worst), kOutlierFraction)
        << "tip inside: worst " << worst;
    std::size_t atStart = 0;
    for (const auto& p : images[0].pixels) atStart += p.hit && std::abs(p.depth - 2) < 1e-4;
    EXPECT_GT(atStart, 3000u) << "centre pixel depth " << images[0].pixels[36 * 72 + 36].depth
                              << " hit " << images[0].pixels[36 * 72 + 36].hit << ", reference "
                              << reference[0].pixels[36 * 72 + 36].depth;
}

TEST_F(GpuRenderer, APassEndsItsRaysAtThePreviousPassDepthAndTheTwoComposeByDepth) {
    // Pass 1: the iso surface of the blobs. Pass 2: DVR whose rays end at that surface, so it
    // shows only what lies in front of it. Both against the CPU reference, which traces the
    // same rays with tMax at the first pass's depth; then the two composed by depth.
    const View v = pinholeView();
    const auto pv = placed({60, 52, 44}, v.centre, blobField(blobsAt(v.centre)));
    const Store s = makeStore("passes", pv, 16);
    display::Scene iso = sceneFor(RenderMode::Iso, s.model);
    iso.iso.value = 400;
    const auto surface = gpu(s, v, iso);
    display::Scene withCam = iso;
    withCam.camera = v.camera;
    double worst = 0;
    EXPECT_LT(outlierFraction(RenderMode::Iso, surface, cpu(s, v, withCam), &worst),
              kOutlierFraction);
    const std::vector<float> limits = raycast::depthLimits(surface[0]);
    std::size_t limited = 0;
    for (float l : limits) limited += l >= 0;
    EXPECT_GT(limited, 200u);

    display::Scene dvr = sceneFor(RenderMode::Dvr, s.model);
    gl::VolumeRendererOptions o;
    o.fullQuality = true;
    o.presetDir = kConfig / "presets";
    gl::VolumeRenderer r(*platform_, *s.reader, o);
    display::Scene dvrCam = dvr;
    dvrCam.camera = v.camera;
    const auto front = r.renderPass(v.d, dvrCam, v.images, {limits});
    const auto whole = r.render(v.d, dvrCam, v.images);
    // The reference: the same rays, ending at the surface.
    TransferFunction tf = resolveTransferFunction(dvr.transferFunction, kConfig / "presets");
    const RenderSetup setup = makeRenderSetup(dvrCam, s.reference.geometry, tf, &v.d,
                                              &s.reader->metadata().labels);
    RenderedImage ref;
    ref.width = v.d.imageWidth();
    ref.height = v.d.imageHeight();
    for (int y = 0; y < ref.height; ++y)
        for (int x = 0; x < ref.width; ++x) {
            Ray ray = displayRay(v.d, &*v.camera, 0, x, y);
            const float l = limits[std::size_t(y) * ref.width + x];
            if (l >= 0) ray.tMax = l;
            ref.pixels.push_back(traceRay(setup, s.reference, ray));
        }
    EXPECT_LT(outlierFraction(RenderMode::Dvr, front, {ref}, &worst), kOutlierFraction)
        << "worst " << worst;
    // Not vacuous: the surface hides what lies behind it, so the limited pass is thinner.
    std::size_t thinner = 0;
    for (std::size_t k = 0; k < front[0].pixels.size(); ++k)
        thinner += front[0].pixels[k].color.a + 0.02 < whole[0].pixels[k].color.a;
    EXPECT_GT(thinner, 100u);
    // The DVR pass (depth 0, in front) over the surface, on the GPU and on the CPU.
    const RenderedImage composed = raycast::composeByDepth(front[0], surface[0]);
    const RenderedImage refComposed = raycast::composeByDepth(ref, cpu(s, v, withCam)[0]);
    EXPECT_LT(outlierFraction(RenderMode::Dvr, {composed}, {refComposed}, &worst),
              kOutlierFraction)
        << "worst " << worst;
    EXPECT_THROW(r.renderPass(v.d, dvrCam, v.images, {}), std::invalid_argument);
    EXPECT_THROW(r.renderPass(v.d, dvrCam, v.images, {std::vector<float>(3)}),
                 std::invalid_argument);
}

namespace {

// A volume large enough that the blobs' tails lie inside it (the closed forms integrate the
// whole line), viewed by a pinhole camera or the light field's projectors.
std::vector<View> analyticViews() {
    View pin = pinholeView(80, 64);
    pin.camera->fovYDeg = 16;
    View lf = everyDisplay()[3];
    return {pin, lf};
}

}  // namespace

TEST_F(GpuRenderer, XrayOfAnisotropicGaussiansEqualsTheClosedFormLineIntegrals) {
    for (const View& v : analyticViews()) {
        const auto blobs = blobsAt(v.centre);
        // The reference's own analytic grid: 0.7 x 0.8 x 0.9 mm, fine enough for 1%.
        const auto pv = raycast::test::placeVolume(
            {144, 136, 120}, {0.7, 0.8, 0.9}, rotation({0, 0, 1}, 20), {10, -20, 35},
            rotation({1, 0.3, 0}, 15), v.centre, blobField(blobs));
        const Store s = makeStore("xray-" + v.name, pv, 32);
        display::Scene scene = sceneFor(RenderMode::Xray, s.model);
        scene.quality.stepVoxels = 0.25;
        const auto images = gpu(s, v, scene);
        double maxExact = 0;
        std::vector<std::pair<double, double>> pairs;
        for (std::size_t i = 0; i < images.size(); ++i)
            for (int y = 0; y < images[i].height; ++y)
                for (int x = 0; x < images[i].width; ++x) {
                    const Ray ray =
                        displayRay(v.d, v.camera ? &*v.camera : nullptr, v.images[i], x, y);
                    double exact = 0;
                    for (const auto& g : blobs)
                        exact += g.lineIntegral(ray.origin, ray.dir, ray.tMin, ray.tMax);
                    maxExact = std::max(maxExact, exact);
                    pairs.emplace_back(exact, images[i].at(x, y).value);
                }
        int significant = 0;
        double worst = 0;
        for (auto [exact, got] : pairs) {
            if (exact < 0.05 * maxExact) continue;
            ++significant;
            worst = std::max(worst, std::abs(got - exact) / exact);
        }
        EXPECT_GT(significant, 80) << v.name;
        EXPECT_LT(worst, kAnalyticXrayRelative) << v.name;
    }
}

TEST_F(GpuRenderer, MipOfOneGaussianAndIsoSurfaceOfASphereMatchTheirClosedForms) {
    for (const View& v : analyticViews()) {
        const Gaussian g(v.centre + Vec3{4, -3, 5}, {12, 10, 14}, rotation({1, 1, 0}, 40), 1000);
        const auto pvMip = placed({100, 90, 80}, v.centre, [&](Vec3 p) { return g(p); });
        const Store mip = makeStore("mip-" + v.name, pvMip, 32);
        const auto mipImages = gpu(mip, v, sceneFor(RenderMode::Mip, mip.model));
        // A sphere as a signed distance (mm): the iso surface 0 is exactly |p - c| = radius.
        const Vec3 c = v.centre + Vec3{3, -2, 4};
        const double radius = 25;
        const auto pvIso = placed({100, 90, 80}, v.centre,
                                  [&](Vec3 p) { return radius - display::length(p - c); });
        const Store iso = makeStore("iso-" + v.name, pvIso, 32);
        display::Scene isoScene = sceneFor(RenderMode::Iso, iso.model);
        isoScene.iso.value = 0;
        const auto isoImages = gpu(iso, v, isoScene);
        int mipChecked = 0, isoChecked = 0;
        double mipWorst = 0, isoWorst = 0;
        for (std::size_t i = 0; i < mipImages.size(); ++i)
            for (int y = 0; y < mipImages[i].height; ++y)
                for (int x = 0; x < mipImages[i].width; ++x) {
                    const Ray ray =
                        displayRay(v.d, v.camera ? &*v.camera : nullptr, v.images[i], x, y);
                    RenderSetup setup = makeRenderSetup(sceneFor(RenderMode::Mip, mip.model),
                                                        mip.reference.geometry, {}, &v.d);
                    const Interval inside = volumeInterval(setup, mip.reference, ray);
                    if (!inside.empty()) {
                        const double exact = g.maxAlong(ray.origin, ray.dir, inside.t0, inside.t1);
                        if (exact > 50) {
                            ++mipChecked;
                            mipWorst = std::max(
                                mipWorst, std::abs(mipImages[i].at(x, y).value - exact) / exact);
                        }
                    }
                    // Ray-sphere: |o + t d - c| = r, first root.
                    const Vec3 oc = ray.origin - c;
                    const double b = dot(oc, ray.dir), q = dot(oc, oc) - radius * radius;
                    const double disc = b * b - q;
                    const RayResult& hit = isoImages[i].at(x, y);
                    // Away from the silhouette (incidence cosine > 0.3), where a depth error is
                    // the field's interpolation error over a grazing gradient.
                    if (disc > 0.09 * radius * radius) {
                        const double t = -b - std::sqrt(disc);
                        ASSERT_TRUE(hit.hit) << v.name << " pixel " << x << "," << y;
                        ++isoChecked;
                        isoWorst = std::max(isoWorst, std::abs(hit.depth - t));
                    } else if (disc < -0.09 * radius * radius) {
                        EXPECT_FALSE(hit.hit);
                    }
                }
        EXPECT_GT(mipChecked, 200) << v.name;
        EXPECT_LT(mipWorst, kMipRelative) << v.name;
        EXPECT_GT(isoChecked, 100) << v.name;
        EXPECT_LT(isoWorst, kIsoDepthMm) << v.name;
    }
}

TEST_F(GpuRenderer, BrickBoundariesLeaveNoSeams) {
    // The same volume as 16^3 bricks and as one 64^3 brick: every sample is the same, so the
    // images may differ only by float rounding (no apron, offset or step seam).
    View v = pinholeView(128, 104);
    const auto pv = placed({60, 52, 44}, v.centre, blobField(blobsAt(v.centre)));
    const Store bricked = makeStore("seam-16", pv, 16);
    const Store single = makeStore("seam-64", pv, 64);
    ASSERT_EQ(single.reader->layout().levelCount(), 1);
    ASSERT_GT(bricked.reader->nodes().size(), 30u);
    for (RenderMode mode : {RenderMode::Xray, RenderMode::Dvr, RenderMode::Iso}) {
        const auto a = gpu(bricked, v, sceneFor(mode, bricked.model));
        const auto b = gpu(single, v, sceneFor(mode, single.model));
        double worst = 0;
        const double f = outlierFraction(mode, a, b, &worst);
        EXPECT_EQ(f, 0.0) << display::renderModeName(mode) << " worst " << worst;
    }
}

TEST(WorkgroupTileStride, IsAPermutationThatSpreadsEachThreadsRunOverTheImage) {
    // 1, 12 and 25 tiles (the GPU test below), the bench's 300, a 2560x1440 panel's 14400,
    // an 8K panel's 129600 (w * n/phi would overflow 32 bits) and a prime count.
    for (int n : {1, 2, 12, 25, 300, 14400, 129600, 1000003}) {
        const std::int64_t stride = gl::workgroupTileStride(n);
        ASSERT_GE(stride, 1) << n;
        ASSERT_LE((std::int64_t(n) - 1) * stride, std::int64_t(0xffffffff)) << n;
        std::vector<char> seen(std::size_t(n), 0);
        double firstHalf = 0;
        for (std::int64_t w = 0; w < n; ++w) {
            const std::int64_t t = (w * stride) % n;
            ASSERT_FALSE(seen[std::size_t(t)]) << n << ": tile " << t << " twice";
            seen[std::size_t(t)] = 1;
            if (w < n / 2) firstHalf += double(t);
        }
        // Two threads: the first half of the workgroups covers the image evenly, its mean
        // tile index near the middle (rows in order would give n / 4, 0.25 n off).
        if (n >= 12) {
            EXPECT_NEAR(firstHalf / double(n / 2), 0.5 * (n - 1), 0.1 * n) << n;
        }
    }
}

TEST(CasterTileEdge, Is32OnCpuRasterizers16OnGpusAndRefusesWhatAWorkgroupCannotHold) {
    gl::GlCapabilities gpu;
    gpu.renderer = "NVIDIA H100 PCIe/PCIe/SSE2";
    gpu.maxComputeInvocations = 1024;
    gl::GlCapabilities cpu = gpu;
    cpu.renderer = "llvmpipe (LLVM 15.0.6, 256 bits)";
    gl::GlCapabilities softDevice = gpu;
    softDevice.softwareDevice = true;
    EXPECT_EQ(gl::casterTileEdge(gpu), 16);
    EXPECT_EQ(gl::casterTileEdge(cpu), 32);
    EXPECT_EQ(gl::casterTileEdge(softDevice), 32);
    gl::GlCapabilities swiftShader = gpu;
    swiftShader.renderer = "Google SwiftShader";
    EXPECT_TRUE(swiftShader.cpuRasterizer());
    EXPECT_FALSE(gpu.cpuRasterizer());
    EXPECT_EQ(gl::casterTileEdge(gpu, 8), 8);
    EXPECT_EQ(gl::casterTileEdge(cpu, 1), 1);
    EXPECT_EQ(gl::casterTileEdge(gpu, 32), 32);
    for (int bad : {-16, 3, 12, 64})
        EXPECT_THROW(gl::casterTileEdge(gpu, bad), gl::GlError) << bad;
    gl::GlCapabilities small = gpu;
    small.maxComputeInvocations = 512;  // a 32x32 workgroup does not fit
    EXPECT_THROW(gl::casterTileEdge(small, 32), gl::GlError);
    EXPECT_EQ(gl::casterTileEdge(small, 16), 16);
    gl::GlCapabilities smallCpu = cpu;
    smallCpu.maxComputeInvocations = 512;
    EXPECT_EQ(gl::casterTileEdge(smallCpu), 16);
}

TEST_F(GpuRenderer, EveryPixelIsCastOnceWhateverItsSimdBlockAndTileOrder) {
    // The shader packs each SIMD group's lanes into a pixel block and visits tiles in a
    // strided order: a wrong map would drop, repeat or move pixels. Image sizes that are not
    // multiples of any tile edge, 3 to 60 tiles per image, two images in one dispatch.
    View pin = pinholeView(61, 45);
    View lf = everyDisplay()[3];
    lf.d.lightField.projectorWidth = 71;
    lf.d.lightField.projectorHeight = 75;
    lf.images = {0, 95};
    for (View* v : {&pin, &lf}) {
        const auto pv = placed({60, 52, 44}, v->centre, blobField(blobsAt(v->centre)));
        const Store s = makeStore("simd-" + v->name, pv, 16);
        display::Mat4 zoom;
        for (int a = 0; a < 3; ++a) zoom.m[a * 5] = v->zoom;
        const display::Mat4 model = display::multiply(
            raycast::test::translation(v->centre),
            display::multiply(zoom, display::multiply(raycast::test::translation(-v->centre),
                                                      s.model)));
        display::Scene scene = sceneFor(RenderMode::Xray, model);
        if (v->camera) scene.camera = v->camera;
        const auto reference = cpu(s, *v, scene);
        std::vector<RenderedImage> first;
        // Lanes 0: the driver's (llvmpipe: 8, 2x4 blocks); 1: rows; 32: 4x8 blocks (a GPU
        // warp); 6: not a power of two (rows). Tile edge 0: the device's (llvmpipe: 32).
        for (auto [lanes, edge] : std::vector<std::pair<int, int>>{
                 {0, 0}, {1, 0}, {32, 0}, {6, 0}, {0, 16}, {0, 8}, {32, 16}, {0, 4}}) {
            gl::VolumeRendererOptions o;
            o.fullQuality = true;
            o.presetDir = kConfig / "presets";
            o.simdLanes = lanes;
            o.tileEdge = edge;
            gl::VolumeRenderer r(*platform_, *s.reader, o);
            EXPECT_EQ(r.tileEdge(), edge ? edge : gl::casterTileEdge(platform_->capabilities()));
            const auto images = r.render(v->d, scene, v->images);
            double worst = 0;
            EXPECT_EQ(outlierFraction(RenderMode::Xray, images, reference, &worst), 0.0)
                << v->name << " lanes " << lanes << " tile edge " << r.tileEdge() << " worst "
                << worst;
            if (first.empty()) {
                first = images;
                continue;
            }
            for (std::size_t i = 0; i < images.size(); ++i)
                for (std::size_t k = 0; k < images[i].pixels.size(); ++k)
                    // Not bit-identical: decode order places bricks in other slots, so texture
                    // coordinates round differently.
                    ASSERT_NEAR(images[i].pixels[k].value, first[i].pixels[k].value,
                                1e-4 * std::abs(first[i].pixels[k].value) + 1e-6)
                        << v->name << " lanes " << lanes << " tile edge " << edge << " image "
                        << i << " pixel " << k;
        }
    }
}

TEST_F(GpuRenderer, SkippingInvisibleCellsChangesNoPixelAndTakesFewerSamples) {
    // Small blobs in a large empty volume: most of each visible brick is empty cells, as the
    // air around a patient is.
    View v = pinholeView(112, 96);
    v.camera->fovYDeg = 10;
    const Vec3 c = v.centre + Vec3{6, -4, 3};
    const std::vector<Gaussian> blobs{Gaussian(c, {8, 6, 9}, rotation({1, 2, 3}, 35), 1200.0),
                                      Gaussian(c + Vec3{-16, 12, 6}, {6, 7, 6},
                                               rotation({-2, 1, 0.5}, 70), 900.0)};
    const auto pv = placed({90, 84, 76}, v.centre, blobField(blobs));
    const Store s = makeStore("skip-cells", pv, 32, [&](int i, int j, int k) {
        const double f = pv.volume.values[std::size_t((k * 84 + j) * 90 + i)];
        return std::uint16_t(f > 800 ? 2 : (f > 300 ? 1 : 0));
    });
    // Labels twice: both shown, then label 1 hidden (its cells drop out of the boxes).
    const std::pair<RenderMode, bool> cases[] = {{RenderMode::Dvr, false},
                                                 {RenderMode::Iso, false},
                                                 {RenderMode::Labels, false},
                                                 {RenderMode::Labels, true}};
    for (const auto& [mode, hideOne] : cases) {
        for (double et : {1.0, 0.95}) {
            display::Scene scene = sceneFor(mode, s.model);
            scene.camera = v.camera;
            scene.quality.earlyTermination = et;
            if (hideOne) scene.labels = {display::LabelStyle{1, {1, 0.4, 0.2, 1}, false}};
            gl::RenderStats with, without;
            const auto a = skipping(s, v, scene, true, with);
            const auto b = skipping(s, v, scene, false, without);
            std::size_t shown = 0;
            double worstColour = 0, worstDepth = 0;
            for (std::size_t k = 0; k < a[0].pixels.size(); ++k) {
                const RayResult& p = a[0].pixels[k];
                const RayResult& q = b[0].pixels[k];
                ASSERT_EQ(p.hit, q.hit) << display::renderModeName(mode) << " pixel " << k;
                worstColour = std::max({worstColour, std::abs(p.color.r - q.color.r),
                                        std::abs(p.color.g - q.color.g),
                                        std::abs(p.color.b - q.color.b),
                                        std::abs(p.color.a - q.color.a)});
                if (mode == RenderMode::Iso && p.hit)
                    worstDepth = std::max(worstDepth, std::abs(p.depth - q.depth));
                shown += (mode == RenderMode::Iso ? p.hit : p.color.a > 0.01) ? 1 : 0;
            }
            EXPECT_GT(shown, a[0].pixels.size() / 50) << display::renderModeName(mode);
            // Only samples of alpha 0 (or below the iso value) are left out: the transfer-
            // function table's nearest texel may give such a sample 1e-5 at an edge.
            EXPECT_LT(worstColour, 1e-4) << display::renderModeName(mode) << " et " << et;
            EXPECT_LT(worstDepth, 1e-3) << display::renderModeName(mode) << " et " << et;
            EXPECT_LT(double(with.samples), 0.7 * double(without.samples))
                << display::renderModeName(mode) << " et " << et << ": " << with.samples
                << " samples with skipping, " << without.samples << " without";
        }
    }
}

TEST_F(GpuRenderer, SkippingCellsKeepsRaysThatRunAlongTheFacesBetweenCellsAndOctants) {
    // Rays exactly parallel to z, some lying on the plane between cells 3 and 4 on x (the
    // octants' plane, voxel x = 15.5, cell coordinate exactly 4), others on cell and voxel faces
    // elsewhere. Tissue straddles that plane (both octants' boxes end on it) or lies above it
    // only; skipping must keep every visible sample either way.
    for (const int first : {14, 17}) {
        // Voxel (i, j, k) sits at world (i - 19.5, j - 17.5, k - 14.5).
        auto pv = raycast::test::placeVolume({40, 36, 30}, {1, 1, 1}, display::Mat4{}, {0, 0, 0},
                                             display::Mat4{}, {0, 0, 0}, [first](Vec3 p) {
                                                 const double i = p.x + 19.5, j = p.y + 17.5,
                                                              k = p.z + 14.5;
                                                 const bool tissue = i >= first - 0.5 &&
                                                                     i <= 19.5 && j >= 6 &&
                                                                     j <= 27 && k >= 5;
                                                 return tissue ? 700.0 + 8 * j : 0.0;
                                             });
        const Store s = makeStore("octant-faces-" + std::to_string(first), pv, 32);
        View v = pinholeView(48, 40);
        v.camera->type = display::CameraType::Orthographic;
        v.camera->eye = {-3.75, 0.5, -100};  // pixel 23's centre at voxel x = 15.5
        v.camera->lookAt = {-3.75, 0.5, 0};
        v.camera->up = {0, -1, 0};
        v.camera->heightMm = 20;  // 0.5 mm pixels: centres on voxel centres and faces
        display::Scene unlit = sceneFor(RenderMode::Dvr, s.model);
        unlit.shading = display::Shading{1, 0, 0, 1};
        for (const display::Scene& base :
             {sceneFor(RenderMode::Dvr, s.model), unlit, sceneFor(RenderMode::Iso, s.model)}) {
            display::Scene scene = base;
            scene.camera = v.camera;
            gl::RenderStats with, without;
            const auto a = skipping(s, v, scene, true, with);
            const auto b = skipping(s, v, scene, false, without);
            double worst = 0;
            std::size_t onPlane = 0;
            for (std::size_t k = 0; k < a[0].pixels.size(); ++k) {
                const RayResult& p = a[0].pixels[k];
                const RayResult& q = b[0].pixels[k];
                ASSERT_EQ(p.hit, q.hit) << "pixel " << k;
                worst = std::max({worst, std::abs(p.color.r - q.color.r),
                                  std::abs(p.color.a - q.color.a), std::abs(p.depth - q.depth)});
                if (k % 48 == 23 && (scene.mode == RenderMode::Iso ? p.hit : p.color.a > 0.1))
                    ++onPlane;
            }
            const std::string what = std::string(display::renderModeName(scene.mode)) + " from x " +
                                     std::to_string(first);
            // A lost sample costs alpha 0.1 or more. Rays on the faces of voxels at the tissue's
            // edge (a step of 700) see float rounding of their position as 1.6e-4 in alpha, with
            // the old single box per brick as with the octants' boxes.
            EXPECT_LT(worst, 1e-3) << what;
            // The tissue from x = 14 covers the plane's column of rays; from 17 it does not.
            if (first == 14) {
                EXPECT_GE(onPlane, 15u) << what;
            }
            EXPECT_LT(with.samples, without.samples) << what;
        }
    }
}

TEST_F(GpuRenderer, SkippingCellsKeepsTheCutLastStepOfRaysWithoutCorrectedAlpha) {
    // Matter up to the far faces: a ray's last leaf has visible cells up to its exit, where
    // the last step is cut short. Boundary enhancement takes the per-sample pow path, whose
    // loop samples that cut step itself (corrected DVR samples it after the walk).
    View v = pinholeView(64, 56);
    const Vec3 c = v.centre;
    const auto pv = placed({64, 64, 64}, c, [c](Vec3 p) {
        return 700.0 * std::clamp((p.z - c.z + 4.0) / 12.0, 0.0, 1.0);
    });
    const Store s = makeStore("skip-cut-step", pv, 32);
    display::Scene scene = sceneFor(RenderMode::Dvr, s.model);
    scene.camera = v.camera;
    scene.boundaryEnhancement = {true, 0.3, 1.5, 1.0, 150};
    gl::RenderStats with, without;
    const auto a = skipping(s, v, scene, true, with), b = skipping(s, v, scene, false, without);
    double worst = 0;
    std::size_t shown = 0;
    for (std::size_t k = 0; k < a[0].pixels.size(); ++k) {
        const auto& p = a[0].pixels[k].color;
        const auto& q = b[0].pixels[k].color;
        worst = std::max({worst, std::abs(p.r - q.r), std::abs(p.g - q.g), std::abs(p.b - q.b),
                          std::abs(p.a - q.a)});
        shown += p.a > 0.05 ? 1 : 0;
    }
    EXPECT_GT(shown, a[0].pixels.size() / 4);
    EXPECT_LT(worst, 1e-4);
    EXPECT_LT(with.samples, without.samples);  // the empty front half is skipped
}

TEST_F(GpuRenderer, CellBoxesFollowTheTransferFunctionIsoValueAndLabelsFromFrameToFrame) {
    // One renderer, frames whose visible range moves: a MIP frame first (its bricks are
    // decoded without cell ranges), then DVR that shows only the blobs' cores, then their
    // tails (cells invisible before become visible), then iso values down and up, then label
    // sets. Each frame must match a fresh renderer's, and skip as much.
    View v = pinholeView(96, 80);
    const auto pv = placed({70, 64, 58}, v.centre, blobField(blobsAt(v.centre)));
    const Store s = makeStore("cell-box-frames", pv, 32, [&](int i, int j, int k) {
        const double f = pv.volume.values[std::size_t((k * 64 + j) * 70 + i)];
        return std::uint16_t(f > 800 ? 2 : (f > 300 ? 1 : 0));
    });
    auto options = [] {
        gl::VolumeRendererOptions o;
        o.fullQuality = true;
        o.presetDir = kConfig / "presets";
        return o;
    };
    gl::VolumeRenderer kept(*platform_, *s.reader, options());
    std::vector<display::Scene> frames;
    display::Scene cores = sceneFor(RenderMode::Dvr, s.model);
    cores.transferFunction.points = {{900, {1, 0.8, 0.6, 0}}, {1400, {1, 1, 1, 0.6}}};
    display::Scene tails = sceneFor(RenderMode::Dvr, s.model);
    tails.transferFunction.points = {{5, {1, 0.8, 0.6, 0}}, {400, {1, 0.6, 0.4, 0.05}}};
    // Unlit: the same channel (scalars only) as MIP, so the pool and its bricks are kept.
    cores.shading = tails.shading = display::Shading{1, 0, 0, 1};
    display::Scene isoHigh = sceneFor(RenderMode::Iso, s.model), isoLow = isoHigh;
    isoHigh.iso.value = 900;
    isoLow.iso.value = 60;
    const display::Scene mip = sceneFor(RenderMode::Mip, s.model);
    // Labels: a new channel (a new pool), then the visible set shrinks and grows again.
    const display::Scene labelsAll = sceneFor(RenderMode::Labels, s.model);
    display::Scene labelsTwo = labelsAll;
    labelsTwo.labels = {display::LabelStyle{1, {1, 0.4, 0.2, 1}, false}};
    for (const auto& f : {mip, cores, tails, cores, isoHigh, isoLow, isoHigh, labelsTwo,
                          labelsAll, labelsTwo, cores}) {
        display::Scene scene = f;
        scene.camera = v.camera;
        const auto a = kept.render(v.d, scene, v.images);
        gl::VolumeRenderer fresh(*platform_, *s.reader, options());
        const auto b = fresh.render(v.d, scene, v.images);
        // Within rounding of sample positions at leaf faces (the slots differ).
        EXPECT_LE(double(kept.stats().samples), 1.001 * double(fresh.stats().samples))
            << display::renderModeName(scene.mode) << ": a kept brick skips less";
        std::size_t shown = 0;
        double worstColour = 0, worstDepth = 0;
        for (std::size_t k = 0; k < a[0].pixels.size(); ++k) {
            const RayResult& p = a[0].pixels[k];
            const RayResult& q = b[0].pixels[k];
            ASSERT_EQ(p.hit, q.hit) << display::renderModeName(scene.mode) << " pixel " << k;
            // Relative where MIP's colour is the value itself (up to ~1500).
            worstColour = std::max({worstColour,
                                    std::abs(p.color.r - q.color.r) / std::max(1.0, std::abs(q.color.r)),
                                    std::abs(p.color.a - q.color.a)});
            if (p.hit && scene.mode == RenderMode::Iso)
                worstDepth = std::max(worstDepth, std::abs(p.depth - q.depth));
            shown += (scene.mode == RenderMode::Iso  ? p.hit
                      : scene.mode == RenderMode::Mip ? p.value > 100
                                                      : p.color.a > 0.01)
                         ? 1
                         : 0;
        }
        // Bricks sit in other slots of the kept pool (the decode order decides which), which
        // moves texture coordinates by float rounding: 1.3e-5 seen. Stale boxes cut off whole
        // tails (alpha 0.05 per voxel).
        EXPECT_LT(worstColour, 1e-4) << display::renderModeName(scene.mode);
        EXPECT_LT(worstDepth, 1e-3) << display::renderModeName(scene.mode);
        EXPECT_GT(shown, a[0].pixels.size() / 50) << display::renderModeName(scene.mode);
    }
}

TEST_F(GpuRenderer, StaysFiniteAndAccurateWhereCastersBreak) {
    const View base = pinholeView(64, 48);
    const auto pv = placed({60, 52, 44}, base.centre, blobField(blobsAt(base.centre)));
    const Store s = makeStore("stable", pv, 16);
    auto compare = [&](const View& v, const display::Scene& scene, const std::string& what) {
        display::Scene withCam = scene;
        if (v.camera) withCam.camera = v.camera;
        double worst = 0;
        const double f = outlierFraction(scene.mode, gpu(s, v, scene), cpu(s, v, withCam), &worst);
        EXPECT_LT(f, kOutlierFraction) << what << " worst " << worst;
    };
    // The camera inside the volume.
    View inside = base;
    inside.camera->eye = base.centre + Vec3{2, 3, -5};
    inside.camera->fovYDeg = 70;
    for (RenderMode m : {RenderMode::Xray, RenderMode::Dvr, RenderMode::Mip})
        compare(inside, sceneFor(m, s.model), "camera inside");
    // Huge steps.
    display::Scene huge = sceneFor(RenderMode::Dvr, s.model);
    huge.quality.stepVoxels = 40;
    compare(base, huge, "huge steps");
    huge.mode = RenderMode::Xray;
    compare(base, huge, "huge steps x-ray");
    // A one-value spike in the transfer function.
    display::Scene spike = sceneFor(RenderMode::Dvr, s.model);
    spike.transferFunction.points = {{499.5, {1, 1, 1, 0}}, {500, {1, 0.5, 0.2, 1}},
                                     {500, {1, 1, 1, 0}}};
    compare(base, spike, "spike");
}

TEST_F(GpuRenderer, AxisParallelRaysOneSliceVolumesAndZeroGradients) {
    // An axis-aligned volume seen by an orthographic camera along +z: every ray is exactly
    // axis-parallel and half of them run along brick faces (the volume is not a multiple of
    // the brick size either).
    for (brick::Index3 dims : {brick::Index3{37, 33, 21}, brick::Index3{37, 33, 1}}) {
        auto pv = raycast::test::placeVolume(dims, {1, 1, 1}, display::Mat4{}, {0, 0, 0},
                                             display::Mat4{}, {0, 0, 0}, [](Vec3 p) {
                                                 return 600 + 10 * p.x - 4 * p.y;
                                             });
        const Store s = makeStore("axis-" + std::to_string(dims[2]), pv, 16);
        View v = pinholeView(48, 40);
        v.camera->type = display::CameraType::Orthographic;
        v.camera->eye = {0.0, 0.0, -100};
        v.camera->lookAt = {0.0, 0.0, 0};
        v.camera->up = {0, -1, 0};
        v.camera->heightMm = 40;  // 1 mm pixels: ray centres on voxel faces and centres
        for (RenderMode m : {RenderMode::Xray, RenderMode::Mip, RenderMode::Dvr}) {
            display::Scene scene = sceneFor(m, s.model);
            display::Scene withCam = scene;
            withCam.camera = v.camera;
            double worst = 0;
            EXPECT_LT(outlierFraction(m, gpu(s, v, scene), cpu(s, v, withCam), &worst),
                      kOutlierFraction)
                << dims[2] << " slices " << display::renderModeName(m) << " worst " << worst;
        }
    }
    // Zero gradients: a homogeneous volume shades as its unlit colour, never NaN.
    auto flat = raycast::test::placeVolume({40, 40, 40}, {1, 1, 1}, display::Mat4{}, {0, 0, 0},
                                           display::Mat4{}, {64, 64, 64},
                                           [](Vec3) { return 900.0; });
    const Store s = makeStore("flat", flat, 16);
    View v = pinholeView(48, 40);
    display::Scene scene = sceneFor(RenderMode::Dvr, s.model);
    scene.boundaryEnhancement = {true, 0.2, 1, 1, 100};
    scene.viewDependentTransparency = {true, 1, 0.5, 2, 100};
    display::Scene withCam = scene;
    withCam.camera = v.camera;
    double worst = 0;
    EXPECT_LT(outlierFraction(RenderMode::Dvr, gpu(s, v, scene), cpu(s, v, withCam), &worst),
              kOutlierFraction)
        << "flat worst " << worst;
}

TEST_F(GpuRenderer, UnderBudgetPressureCoarseStandInsLeaveNoHoles) {
    View v = pinholeView(80, 64);
    const auto pv = placed({100, 90, 80}, v.centre, blobField(blobsAt(v.centre)));
    const Store s = makeStore("budget", pv, 16);
    const display::Scene scene = sceneFor(RenderMode::Xray, s.model);
    gl::RenderStats full, tight;
    const auto reference = gpu(s, v, scene, true, 256ull << 20, &full);
    // Room for a handful of bricks: coarse ancestors stand in for most of the volume.
    const std::uint64_t slot = std::uint64_t(18 * 18 * 18) * 4 + 48;
    const auto pressured = gpu(s, v, scene, true, 12 * slot, &tight);
    EXPECT_FALSE(full.budgetLimited);
    EXPECT_TRUE(tight.budgetLimited);
    EXPECT_LE(tight.poolSlots, 12);
    double maxRef = 0;
    for (const auto& p : reference[0].pixels) maxRef = std::max(maxRef, p.value);
    int compared = 0;
    double worst = 0;
    for (std::size_t k = 0; k < reference[0].pixels.size(); ++k) {
        const auto& r = reference[0].pixels[k];
        const auto& p = pressured[0].pixels[k];
        ASSERT_TRUE(std::isfinite(p.value));
        if (r.value < 0.05 * maxRef) continue;
        ++compared;
        // No hole: every ray that sees the volume still integrates it, from coarser bricks.
        EXPECT_GT(p.value, 0.5 * r.value);
        worst = std::max(worst, std::abs(p.value - r.value) / r.value);
    }
    EXPECT_GT(compared, 200);
    EXPECT_LT(worst, 0.5);  // coarse levels blur the blobs; they never drop them
}

TEST_F(GpuRenderer, ProgressiveFramesAreNeverHoledAndConvergeToTheFullImage) {
    View v = pinholeView(80, 64);
    const auto pv = placed({100, 90, 80}, v.centre, blobField(blobsAt(v.centre)));
    const Store s = makeStore("progressive", pv, 16);
    display::Scene scene = sceneFor(RenderMode::Xray, s.model);
    scene.camera = v.camera;
    const auto converged = gpu(s, v, scene);

    gl::VolumeRendererOptions o;
    o.fullQuality = true;
    o.decodeThreads = 1;
    o.frameLoadBudgetMs = 0;  // only the pinned coarse levels are waited for
    gl::VolumeRenderer r(*platform_, *s.reader, o);
    double maxRef = 0;
    for (const auto& p : converged[0].pixels) maxRef = std::max(maxRef, p.value);
    bool sawPartial = false;
    for (int frame = 0; frame < 400; ++frame) {
        const auto img = r.render(v.d, scene, v.images);
        for (std::size_t k = 0; k < img[0].pixels.size(); ++k) {
            const double want = converged[0].pixels[k].value;
            ASSERT_TRUE(std::isfinite(img[0].pixels[k].value));
            // Never holed: coarse stand-ins integrate what the converged image shows.
            if (want > 0.05 * maxRef) {
                ASSERT_GT(img[0].pixels[k].value, 0.5 * want) << frame;
            }
        }
        if (!r.stats().converged) {
            sawPartial = true;
            continue;
        }
        // Converged: the same bricks, the same samples as the frame that waited for all.
        for (std::size_t k = 0; k < img[0].pixels.size(); ++k)
            ASSERT_NEAR(img[0].pixels[k].value, converged[0].pixels[k].value,
                        1e-5 * maxRef + 1e-6);
        EXPECT_TRUE(sawPartial) << "the first frame should not have had every brick";
        return;
    }
    FAIL() << "did not converge in 400 frames";
}

TEST_F(GpuRenderer, BoundaryEnhancementAndViewDependentTransparencyMatchTheReference) {
    const View v = pinholeView(96, 80);
    const auto pv = placed({60, 52, 44}, v.centre, blobField(blobsAt(v.centre)));
    const Store s = makeStore("modulation", pv, 16);
    for (int which = 0; which < 3; ++which) {
        display::Scene scene = sceneFor(RenderMode::Dvr, s.model);
        if (which != 1) scene.boundaryEnhancement = {true, 0.3, 1.5, 1.0, 150};
        if (which != 0) scene.viewDependentTransparency = {true, 0.4, 1.0, 2.0, 100};
        display::Scene withCam = scene;
        withCam.camera = v.camera;
        double worst = 0;
        EXPECT_LT(outlierFraction(RenderMode::Dvr, gpu(s, v, scene), cpu(s, v, withCam), &worst),
                  kOutlierFraction)
            << "modulation " << which << " worst " << worst;
    }
}

TEST_F(GpuRenderer, UnlitDvrTakesTheAmbientTermOnEverySample) {
    // Unlit DVR takes the caster's paired-sample loop; its colour must still be scaled by the
    // ambient term like the reference's (and the loop's own odd last sample).
    const View v = pinholeView(96, 80);
    const auto pv = placed({60, 52, 44}, v.centre, blobField(blobsAt(v.centre)));
    const Store s = makeStore("unlit", pv, 16);
    for (double ambient : {1.0, 0.4}) {
        display::Scene scene = sceneFor(RenderMode::Dvr, s.model);
        scene.shading = {ambient, 0, 0, 24};
        scene.quality.earlyTermination = 0.99;
        display::Scene withCam = scene;
        withCam.camera = v.camera;
        const auto reference = cpu(s, v, withCam);
        double brightest = 0;
        for (const auto& img : reference)
            for (const auto& p : img.pixels) brightest = std::max(brightest, double(p.color.r));
        EXPECT_GT(brightest, 0.2 * ambient) << "the reference shows the blobs";
        double worst = 0;
        EXPECT_LT(outlierFraction(RenderMode::Dvr, gpu(s, v, scene), reference, &worst),
                  kOutlierFraction)
            << "ambient " << ambient << " worst " << worst;
    }
}

TEST_F(GpuRenderer, TransferFunctionTablesTakeTheFewestTexelsThatHoldTheFunction) {
    // The DVR table holds the function at texel centres over its points' range, read nearest:
    // half a texel's change of any channel must stay within 1/512. The CT soft-tissue preset's
    // gentlest slopes allow 4096 texels, the CTA preset's steep vessel ramp needs 16384, and a
    // one-value spike none (the exact scan). Each renders like the CPU reference.
    const View v = pinholeView(80, 64);
    const auto pv = placed({60, 52, 44}, v.centre, blobField(blobsAt(v.centre)));
    const Store s = makeStore("tf-table", pv, 16);
    const auto worstHalfTexelChange = [](const std::vector<display::TfPoint>& pts, int texels) {
        const double texel = (pts.back().value - pts.front().value) / (texels - 1);
        double worst = 0;
        for (std::size_t i = 1; i < pts.size(); ++i)
            for (int c = 0; c < 4; ++c) {
                const double change = std::abs(pts[i].rgba[c] - pts[i - 1].rgba[c]);
                if (change > 0)
                    worst = std::max(worst, change * texel / (2 * (pts[i].value - pts[i - 1].value)));
            }
        return worst;
    };
    struct Case {
        std::string preset;
        int texels;
    };
    for (const Case& c : {Case{"ct-soft-tissue", 4096}, Case{"cta-vessels", 16384},
                          Case{"spike", 0}}) {
        display::Scene scene = sceneFor(RenderMode::Dvr, s.model);
        if (c.preset == "spike") {
            scene.transferFunction.points = {{499.5, {1, 1, 1, 0}}, {500, {1, 0.5, 0.2, 1}},
                                             {500, {1, 1, 1, 0}}};
        } else {
            scene.transferFunction.points.clear();
            scene.transferFunction.preset = c.preset;
            const std::vector<display::TfPoint> points =
                raycast::resolveTransferFunction(scene.transferFunction, kConfig / "presets")
                    .points();
            ASSERT_GE(points.size(), 2u);
            // The expectation from the rule itself: this size holds it, half of it does not.
            EXPECT_LE(worstHalfTexelChange(points, c.texels), 1.0 / 512) << c.preset;
            if (c.texels > 4096) {
                EXPECT_GT(worstHalfTexelChange(points, c.texels / 2), 1.0 / 512);
            }
        }
        gl::RenderStats stats;
        const auto images = gpu(s, v, scene, true, 256ull << 20, &stats);
        EXPECT_EQ(stats.tfTableTexels, c.texels) << c.preset;
        display::Scene withCam = scene;
        withCam.camera = v.camera;
        double worst = 0;
        EXPECT_LT(outlierFraction(RenderMode::Dvr, images, cpu(s, v, withCam), &worst),
                  kOutlierFraction)
            << c.preset << " worst " << worst;
    }
}
