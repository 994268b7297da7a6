/// @brief Pixel-space coherence: off is per-pixel casting bit for bit; on, it casts a fraction
/// of the rays of an endoscopic view within a stated error; its documented failure is a
/// one-pixel line inside a tile whose corners agree.
#include "AnalyticVolume.h"

#include "lightbox/raycast/EndoscopeCamera.h"
#include "lightbox/raycast/PixelCoherence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

using namespace lightbox;
using namespace lightbox::raycast;
using raycast::test::rotation;

namespace {

// The coherent endoscopic view must stay this close to the per-pixel one (PSNR of the colour
// clamped to [0, 1]); the tolerances of the fill are the defaults: 0.03 per channel, 1 mm.
constexpr double kMinPsnrDb = 40;

bool sameBits(const RayResult& a, const RayResult& b) {
    const double x[] = {a.color.r, a.color.g, a.color.b, a.color.a, a.value, a.depth};
    const double y[] = {b.color.r, b.color.g, b.color.b, b.color.a, b.value, b.depth};
    return std::memcmp(x, y, sizeof x) == 0 && a.hit == b.hit;
}

RayResult flat(double c) {
    RayResult r;
    r.color = {c, c, c, 1};
    r.value = c;
    r.depth = 10;
    r.hit = true;
    return r;
}

struct TubeView {
    test::PlacedVolume pv;
    display::DisplayModel d;
    display::Camera cam;
    RenderSetup setup;
};

// The inside of a bumpy tube (radius 12 mm modulated by 1 mm) through a 45 degree scope.
TubeView tubeView(int size) {
    TubeView t;
    t.pv = test::placeVolume({64, 64, 64}, {1, 1, 1}, rotation({0, 0, 1}, 10), {0, 0, 0},
                             rotation({1, 0, 0}, 5), {0, 0, 0}, [](Vec3 p) {
                                 const double r = std::hypot(p.x, p.y);
                                 const double wall = 12 + 1.0 * std::sin(0.3 * p.z) *
                                                              std::cos(3 * std::atan2(p.y, p.x));
                                 return -500 + 100 * (r - wall);
                             });
    t.d.kind = display::DisplayKind::Endoscope;
    t.d.endoscope.width = t.d.endoscope.height = size;
    t.cam.type = display::CameraType::Endoscope;
    t.cam.eye = {1, -1, -20};
    t.cam.lookAt = {1, -1, 0};
    t.cam.up = {0, 1, 0};
    t.cam.fovDeg = 100;
    t.cam.viewAngleDeg = 45;
    display::Scene scene;
    scene.mode = display::RenderMode::Endoscopy;
    scene.model = t.pv.model;
    t.setup = makeRenderSetup(scene, t.pv.volume.geometry, {}, &t.d);
    return t;
}

}  // namespace

TEST(PixelCoherence, OffIsBitIdenticalToPerPixelCasting) {
    const TubeView t = tubeView(64);
    const RenderedImage img = renderImage(t.setup, t.pv.volume, t.d, &t.cam, 0, 3, nullptr);
    EXPECT_EQ(img.raysCast, 64 * 64);
    const EndoscopeLens lens = endoscopeLens(t.cam, 64, 64);
    int hits = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            const auto ray = endoscopeRay(lens, x, y);
            const RayResult r = ray ? traceRay(t.setup, t.pv.volume, *ray) : noRayResult();
            ASSERT_TRUE(sameBits(r, img.at(x, y))) << x << " " << y;
            hits += r.hit;
        }
    EXPECT_GT(hits, 2500);
}

TEST(PixelCoherence, OnCastsAFractionOfTheRaysWithinTheStatedError) {
    const TubeView t = tubeView(256);
    const RenderedImage full = renderImage(t.setup, t.pv.volume, t.d, &t.cam, 0, 2, nullptr);
    display::PixelCoherence on;
    on.enabled = true;
    const RenderedImage fast = renderImage(t.setup, t.pv.volume, t.d, &t.cam, 0, 2, &on);
    const double fraction = double(fast.raysCast) / double(fast.pixels.size());
    double se = 0;
    for (std::size_t i = 0; i < full.pixels.size(); ++i) {
        const Rgba a = full.pixels[i].color, b = fast.pixels[i].color;
        for (double e : {a.r - b.r, a.g - b.g, a.b - b.b})
            se += std::pow(std::clamp(e, -1.0, 1.0), 2);
        EXPECT_EQ(full.pixels[i].hit, fast.pixels[i].hit) << i;
    }
    const double psnr = 10 * std::log10(1.0 / (se / (3.0 * full.pixels.size())));
    RecordProperty("fraction_cast", std::to_string(fraction));
    RecordProperty("psnr_db", std::to_string(psnr));
    EXPECT_GT(fraction, 0.01);
    EXPECT_LT(fraction, 0.5);
    EXPECT_GT(psnr, kMinPsnrDb);
    // The same image whatever the thread count.
    const RenderedImage one = renderImage(t.setup, t.pv.volume, t.d, &t.cam, 0, 1, &on);
    EXPECT_EQ(one.raysCast, fast.raysCast);
    for (std::size_t i = 0; i < one.pixels.size(); ++i)
        ASSERT_TRUE(sameBits(one.pixels[i], fast.pixels[i])) << i;
}

TEST(PixelCoherence, AOnePixelLineInsideAnAgreeingTileIsLost) {
    // Grey 0.5 everywhere but a bright column x = 3 (inside the first tile column, off its
    // corners) and one at x = 16 (on the corners' grid).
    auto cast = [](int x, int y) { return flat(x == 3 || x == 16 ? 1.0 : 0.5); };
    display::PixelCoherence on;
    on.enabled = true;
    long rays = 0;
    const RenderedImage img = castImage(64, 64, cast, &on, 2, &rays);
    for (int y = 0; y < 64; ++y) {
        // The documented failure: every corner of the tiles around x = 3 agrees, so the line
        // is filled with the grey around it and not seen at all.
        EXPECT_NEAR(img.at(3, y).color.r, 0.5, 1e-12) << y;
        // A line through the corners makes its tiles disagree; subdivision keeps all of it.
        EXPECT_EQ(img.at(16, y).color.r, 1.0) << y;
    }
    EXPECT_LT(rays, 64 * 64 / 2);
    // Without the line at 16 only the corner grid is cast: x, y in {0, 8, ..., 56, 63}.
    long gridRays = 0;
    (void)castImage(64, 64, [](int x, int) { return flat(x == 3 ? 1.0 : 0.5); }, &on, 2,
                    &gridRays);
    EXPECT_EQ(gridRays, 9 * 9);
    // Off, the line is there.
    const RenderedImage all = castImage(64, 64, cast, nullptr, 2, &rays);
    EXPECT_EQ(rays, 64 * 64);
    EXPECT_EQ(all.at(3, 10).color.r, 1.0);
}
