/// @brief The GPU caster on llvmpipe against the CPU reference (every mode, every display
/// model), closed-form images, seams between bricks, and the cases where casters break.
#include "../raycast/AnalyticVolume.h"
#include "MemoryVolume.h"
#include "TestData.h"
#include "gl/HeadlessEglPlatform.h"
#include "gl/VolumeRenderer.h"
#include "lightbox/raycast/RayGeneration.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

#include <cmath>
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
        const auto blobs = blobsAt(v.centre);
        const auto pv = placed({60, 52, 44}, v.centre, [&](Vec3 p) {
            double s = 0;
            for (const auto& g : blobs) s += g(p);
            return s;
        });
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
