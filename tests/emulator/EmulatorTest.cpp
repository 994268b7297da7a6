/// @brief The display emulator end to end: 96 projector images of an analytic volume from the
/// CPU reference, composed into DVI frames, sent through 8-bit PNG, decoded with every header
/// checked, and seen through the emulated screen. From the virtual viewer it matches a pinhole
/// render; elsewhere its vertical error is Agus et al. 2009's projective error (eq. 3-4).
#include "DisplayEmulator.h"

#include "lightbox/compose/FrameComposer.h"
#include "lightbox/display/Scene.h"
#include "lightbox/raycast/ImageMapping.h"
#include "lightbox/raycast/RayFrame.h"
#include "lightbox/raycast/RayGeneration.h"
#include "lightbox/raycast/ReferenceRenderer.h"

#include "TestData.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>

using namespace lightbox;
using display::Vec3;
using dvi::Rgba8Image;
using emulator::ScreenEmulator;
using emulator::ViewerImage;
namespace fs = std::filesystem;

namespace {

const fs::path kConfig(LIGHTBOX_CONFIG_DIR);
constexpr double kPi = std::numbers::pi;

// Agus et al. 2009 section 4.2: the expected viewer V^ = (0, 0, 1000 mm); the object region ends
// 100 mm in front of the screen and 150 mm above its centre; 5.55 mm is its pointing bound.
const Vec3 kVirtualViewer{0, 0, 1000};
const Vec3 kFarthestPoint{0, 150, 100};
constexpr double kPointingBoundMm = 5.55;

// Named tolerances, in 8-bit grey levels over the object's pixels (README): each image is
// rounded to 8 bits (0.5 level each), the emulator resamples 1.56 mm projector pixels
// bilinearly, and it blends projectors 0.56 deg apart, whose rays pass up to ~0.5 mm from the
// viewer's at the blobs' depth; on these soft blobs that stays well under one level.
constexpr double kMatchMeanAbs = 0.4;  // 0.25 is the floor: the reference alone is rounded
constexpr double kMatchP99 = 1.5;
constexpr double kMatchMax = 3.0;
// Centroids of the marker on the screen plane: its measured vertical shift must follow
// eq. 3-4 to within this (0.2 projector pixels) plus 2 %.
constexpr double kShiftAbsMm = 0.3;
constexpr double kShiftRel = 0.02;

fs::path reportDir() {
    const char* d = std::getenv("LIGHTBOX_EMULATOR_REPORT_DIR");
    fs::path p = d ? fs::path(d) : test::binDir().parent_path() / "emulator-report";
    fs::create_directories(p);
    return p;
}

display::DisplayModel holovizio() {
    display::DisplayModel d = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    // The pinhole reference has no depth clip; neither may the light field here.
    d.lightField.depthRangeMm = 0;
    return d;
}

struct Blob {
    Vec3 centre;
    double sigma, amp;
};

raycast::DenseVolume blobVolume(const std::vector<Blob>& blobs, Vec3 lo, Vec3 hi, double mm) {
    raycast::DenseVolume v;
    auto& g = v.geometry;
    g.dims = {std::int64_t(std::lround((hi.x - lo.x) / mm)) + 1,
              std::int64_t(std::lround((hi.y - lo.y) / mm)) + 1,
              std::int64_t(std::lround((hi.z - lo.z) / mm)) + 1};
    g.spacing = {mm, mm, mm};
    g.origin = {lo.x, lo.y, lo.z};
    v.values.resize(std::size_t(g.voxelCount()));
    std::size_t n = 0;
    for (std::int64_t k = 0; k < g.dims[2]; ++k)
        for (std::int64_t j = 0; j < g.dims[1]; ++j)
            for (std::int64_t i = 0; i < g.dims[0]; ++i, ++n) {
                const Vec3 p{lo.x + i * mm, lo.y + j * mm, lo.z + k * mm};
                double f = 0;
                for (const Blob& b : blobs) {
                    const Vec3 d = p - b.centre;
                    f += b.amp * std::exp(-0.5 * dot(d, d) / (b.sigma * b.sigma));
                }
                v.values[n] = float(f);
            }
    return v;
}

// X-ray with a fixed window, so every image maps values to grey the same way.
display::Scene xrayScene(double hi) {
    display::Scene s;
    s.mode = display::RenderMode::Xray;
    s.window = display::WindowLevel{hi / 2, hi};
    s.quality.stepVoxels = 0.5;
    return s;
}

Rgba8Image toImage(const raycast::RenderedImage& r, const display::Scene& s) {
    const raycast::GreyWindow w = raycast::greyWindow(r, s.window);
    Rgba8Image im(r.width, r.height);
    for (int y = 0; y < r.height; ++y)
        for (int x = 0; x < r.width; ++x) {
            const auto c = raycast::toRgba8(r.at(x, y), s.mode, w);
            std::copy(c.begin(), c.end(), im.at(x, y));
        }
    return im;
}

std::vector<Rgba8Image> renderProjectors(const display::DisplayModel& d,
                                         const raycast::DenseVolume& v, const display::Scene& s) {
    const raycast::RenderSetup setup = raycast::makeRenderSetup(s, v.geometry, {}, &d);
    std::vector<Rgba8Image> images;
    for (int p = 0; p < d.imageCount(); ++p)
        images.push_back(toImage(raycast::renderImage(setup, v, d, nullptr, p, 2), s));
    return images;
}

Rgba8Image throughPng(const Rgba8Image& im) {
    cv::Mat rgba(im.height, im.width, CV_8UC4, const_cast<std::uint8_t*>(im.rgba.data())), bgr;
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
    std::vector<std::uint8_t> bytes;
    cv::imencode(".png", bgr, bytes);
    const cv::Mat back = cv::imdecode(bytes, cv::IMREAD_COLOR);
    Rgba8Image out(back.cols, back.rows);
    cv::Mat dst(out.height, out.width, CV_8UC4, out.rgba.data());
    cv::cvtColor(back, dst, cv::COLOR_BGR2RGBA);
    return out;
}

// The server's path and the display's: compose, 8-bit RGB transport, decode and check.
std::vector<Rgba8Image> throughDvi(const display::DisplayModel& d, std::uint64_t epoch,
                                   const std::vector<Rgba8Image>& projectors) {
    const compose::FrameComposer composer(d);
    std::vector<Rgba8Image> frames;
    for (const auto& o : composer.compose(epoch, projectors)) frames.push_back(throughPng(o.image));
    std::reverse(frames.begin(), frames.end());  // arrival order does not matter
    emulator::DecodedLightField lf = emulator::decodeLightField(d, frames);
    EXPECT_EQ(lf.epoch, epoch);
    return std::move(lf.projectors);
}

bool sameRgb(const Rgba8Image& a, const Rgba8Image& b) {
    if (a.width != b.width || a.height != b.height) return false;
    for (std::size_t i = 0; i < a.rgba.size(); i += 4)
        if (a.rgba[i] != b.rgba[i] || a.rgba[i + 1] != b.rgba[i + 1] ||
            a.rgba[i + 2] != b.rgba[i + 2])
            return false;
    return true;
}

display::Camera viewerCamera(Vec3 eye, Vec3 lookAt, double halfHeightMm) {
    display::Camera c;
    c.eye = eye;
    c.lookAt = lookAt;
    c.up = {0, 1, 0};
    c.fovYDeg = 2 * std::atan(halfHeightMm / length(lookAt - eye)) * 180 / kPi;
    return c;
}

ViewerImage pinholeReference(const raycast::DenseVolume& v, const display::Scene& s,
                             const display::Camera& camera, int w, int h) {
    display::DisplayModel mono;
    mono.kind = display::DisplayKind::Mono;
    mono.mono.width = w;
    mono.mono.height = h;
    const raycast::RenderSetup setup = raycast::makeRenderSetup(s, v.geometry, {}, &mono);
    const Rgba8Image im = toImage(raycast::renderImage(setup, v, mono, &camera, 0, 2), s);
    ViewerImage out;
    out.width = w;
    out.height = h;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::uint8_t* p = im.at(x, y);
            out.rgb.push_back({double(p[0]), double(p[1]), double(p[2])});
            out.covered.push_back(1);
        }
    return out;
}

struct Difference {
    double meanAbs = 0, p99 = 0, max = 0;
    double coveredFraction = 0;  ///< of the pixels where the reference shows the object
};

// Grey difference (R channel: the images are grey) over the object: pixels the emulated
// screen covers where either image is lit (the black background would dilute the mean).
Difference difference(const ViewerImage& emulated, const ViewerImage& reference) {
    std::vector<double> d;
    std::size_t object = 0, objectCovered = 0;
    for (std::size_t i = 0; i < reference.rgb.size(); ++i) {
        const bool lit = reference.rgb[i][0] > 0;
        object += lit;
        if (!emulated.covered[i]) continue;
        objectCovered += lit;
        if (lit || emulated.rgb[i][0] > 0.5)
            d.push_back(std::abs(emulated.rgb[i][0] - reference.rgb[i][0]));
    }
    Difference r;
    if (d.empty()) return r;
    std::sort(d.begin(), d.end());
    double sum = 0;
    for (double x : d) sum += x;
    r.meanAbs = sum / d.size();
    r.p99 = d[std::size_t(0.99 * (d.size() - 1))];
    r.max = d.back();
    r.coveredFraction = object ? double(objectCovered) / object : 1;
    return r;
}

cv::Mat toMat(const ViewerImage& im, double gain = 1) {
    cv::Mat m(im.height, im.width, CV_8UC1);
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x)
            m.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(im.at(x, y)[0] * gain);
    return m;
}

cv::Mat diffMat(const ViewerImage& a, const ViewerImage& b, double gain) {
    cv::Mat m(a.height, a.width, CV_8UC1);
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x)
            m.at<std::uint8_t>(y, x) =
                cv::saturate_cast<std::uint8_t>(std::abs(a.at(x, y)[0] - b.at(x, y)[0]) * gain);
    return m;
}

// Agus et al. 2009 eq. 3 (the virtual viewer's S^y) and eq. 4 (the real viewer's Sy).
double screenY(Vec3 viewer, Vec3 p) {
    return viewer.y - viewer.z * (viewer.y - p.y) / (viewer.z - p.z);
}

// Intensity-weighted centroid on the screen plane (z = 0) of a camera's view, over pixels
// brighter than a tenth of the brightest.
Vec3 screenCentroid(const ViewerImage& im, const display::Camera& c) {
    double peak = 0;
    for (const auto& p : im.rgb) peak = std::max(peak, p[0]);
    double sw = 0, sx = 0, sy = 0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const double g = im.at(x, y)[0];
            if (g < 0.1 * peak) continue;
            const raycast::Ray r = raycast::pinholeRay(c, im.width, im.height, x, y);
            const Vec3 s = r.origin + r.dir * (-r.origin.z / r.dir.z);
            sw += g;
            sx += g * s.x;
            sy += g * s.y;
        }
    return {sx / sw, sy / sw, 0};
}

}  // namespace

TEST(DisplayEmulator, ProjectorPixelsAreTheRenderersScreenPointsInverted) {
    const display::DisplayModel d = holovizio();
    const ScreenEmulator em(d.lightField, std::vector<Rgba8Image>(96, Rgba8Image(320, 240)));
    for (int p : {0, 17, 47, 95})
        for (auto [px, py] : {std::pair{0, 0}, std::pair{319, 239}, std::pair{100, 37}}) {
            const Vec3 s = raycast::projectorScreenPoint(d.lightField, p, px, py);
            double u = 0, v = 0;
            em.projectorPixel(p, s.x, s.y, u, v);
            EXPECT_NEAR(u, px + 0.5, 1e-9);
            EXPECT_NEAR(v, py + 0.5, 1e-9);
            // The GPU's affine ray model starts the same ray at the same S.
            const raycast::Ray f = raycast::rayFrame(d, nullptr, p).ray(px, py);
            EXPECT_NEAR(f.origin.x, s.x, 1e-9);
            EXPECT_NEAR(f.origin.y, s.y, 1e-9);
            EXPECT_NEAR(f.origin.z, 0, 1e-9);
            // The projector's ray through S heads to the virtual viewer's height at V^z.
            const raycast::Ray r = raycast::projectorRay(d.lightField, p, px, py);
            const double t = (d.lightField.viewerDistanceMm - r.origin.z) / r.dir.z;
            EXPECT_NEAR(r.origin.y + t * r.dir.y, d.lightField.viewerHeightMm, 1e-9);
        }
}

TEST(DisplayEmulator, ScreenPassesTheBeamsHeadingToTheViewerAndDiffusesVertically) {
    const display::DisplayModel d = holovizio();
    const display::LightFieldDisplay& lf = d.lightField;
    // Projector p is a flat grey 2p: what a viewer sees names the projector (fractionally).
    std::vector<Rgba8Image> flat;
    for (int p = 0; p < 96; ++p) flat.emplace_back(320, 240, 2 * p, 2 * p, 2 * p);
    const ScreenEmulator em(lf, flat);
    const double e0 = lf.projectors.front().emitter.x, e1 = lf.projectors.back().emitter.x;
    const double ez = lf.projectors.front().emitter.z;
    int checked = 0;
    for (Vec3 v : {Vec3{0, 0, 1000}, Vec3{-150, 0, 1000}, Vec3{120, 0, 700}, Vec3{40, 0, 1400}})
        for (double sx : {-150.0, -60.0, 0.0, 35.0, 150.0}) {
            // The line from V through S reaches the emitters' line z = Ez here ...
            const double xe = sx + (sx - v.x) * (-ez) / v.z;
            const double f = (xe - e0) / (e1 - e0) * 95;  // ... between projectors floor(f), +1
            const auto c = em.radiance(sx, 20, v);
            if (f < 1 || f > 94) {
                if (f < -2 || f > 97) {
                    EXPECT_FALSE(c) << "no projector heads there";
                }
                continue;
            }
            ASSERT_TRUE(c) << sx;
            EXPECT_NEAR((*c)[0], 2 * f, 0.3) << "V " << v.x << "," << v.z << " S " << sx;
            ++checked;
            // Vertical diffusion: the viewer's height does not matter.
            for (double vy : {-300.0, 250.0}) {
                const auto c2 = em.radiance(sx, 20, {v.x, vy, v.z});
                ASSERT_TRUE(c2);
                EXPECT_DOUBLE_EQ((*c2)[0], (*c)[0]);
            }
        }
    EXPECT_GE(checked, 15);
}

TEST(DisplayEmulator, DecodingChecksEveryHeader) {
    const display::DisplayModel d = holovizio();
    std::vector<Rgba8Image> images;
    for (int p = 0; p < 96; ++p) images.emplace_back(320, 240, p, 255 - p, 40);
    const compose::FrameComposer composer(d);
    std::vector<Rgba8Image> frames, later;
    for (const auto& o : composer.compose(3, images)) frames.push_back(o.image);
    for (const auto& o : composer.compose(4, images)) later.push_back(o.image);
    std::mt19937 rng(5);
    std::shuffle(frames.begin(), frames.end(), rng);
    const auto lf = emulator::decodeLightField(d, frames);
    EXPECT_EQ(lf.epoch, 3u);
    for (int p = 0; p < 96; ++p) EXPECT_EQ(lf.projectors[p], images[p]) << p;

    auto errorOf = [&](const std::vector<Rgba8Image>& f) -> std::string {
        try {
            emulator::decodeLightField(d, f);
        } catch (const emulator::EmulatorError& e) {
            return e.what();
        }
        return "";
    };
    auto mixed = frames;
    mixed[5] = later[0];
    EXPECT_NE(errorOf(mixed).find("epoch 4"), std::string::npos) << errorOf(mixed);
    auto missing = frames;
    missing.pop_back();
    EXPECT_NE(errorOf(missing).find("7 DVI frames"), std::string::npos);
    auto twice = frames;
    twice[1] = twice[0];
    EXPECT_NE(errorOf(twice).find("two frames"), std::string::npos);
    auto damaged = frames;
    damaged[2].at(640, 700)[1] ^= 4;
    EXPECT_NE(errorOf(damaged).find("pixel checksum"), std::string::npos);
    // A frame whose tiles name projectors other than dviTile puts there.
    dvi::DviHeader h{3, 0, 0, {}};
    std::vector<Rgba8Image> tiles;
    for (int t = 0; t < 16; ++t) {
        h.projectors.push_back(t == 2 ? 3 : t == 3 ? 2 : t);
        tiles.push_back(images[h.projectors.back()]);
    }
    auto swapped = frames;
    for (auto& f : swapped)
        if (dvi::decodeDviFrame(f, d.lightField.dvi).header.batch == 0 &&
            dvi::decodeDviFrame(f, d.lightField.dvi).header.output == 0)
            f = dvi::encodeDviFrame(d.lightField.dvi, h, tiles);
    EXPECT_NE(errorOf(swapped).find("tile 2 names projector 3"), std::string::npos)
        << errorOf(swapped);
}

TEST(DisplayEmulator, VirtualViewerSeesWhatAPinholeSees) {
    const display::DisplayModel d = holovizio();
    // Three soft blobs inside the object region (|z| <= 100, |y| <= 150), in front of and
    // behind the screen: X-ray integrals up to ~45 (window 0..60).
    const std::vector<Blob> blobs{
        {{-45, 25, 45}, 13, 1.0}, {{40, -30, -50}, 16, 0.8}, {{5, 50, -5}, 10, 0.9}};
    const raycast::DenseVolume v = blobVolume(blobs, {-100, -90, -85}, {100, 100, 85}, 2.0);
    const display::Scene scene = xrayScene(60);
    const std::vector<Rgba8Image> rendered = renderProjectors(d, v, scene);
    const std::vector<Rgba8Image> decoded = throughDvi(d, 11, rendered);
    // DVI carries RGB: the decoded projector images are the rendered ones, bit for bit.
    for (int p = 0; p < 96; ++p) ASSERT_TRUE(sameRgb(decoded[p], rendered[p])) << "projector " << p;
    const ScreenEmulator em(d.lightField, decoded);

    std::ofstream csv(reportDir() / "view-match.csv");
    csv << "vx_mm,vy_mm,vz_mm,mean_abs_grey,p99_abs_grey,max_abs_grey,covered_fraction\n";
    const int w = 200, h = 200;
    auto measure = [&](Vec3 viewer, ViewerImage* emulatedOut = nullptr,
                       ViewerImage* referenceOut = nullptr) {
        const display::Camera cam = viewerCamera(viewer, {0, 10, 0}, 130);
        const ViewerImage emulated = em.view(cam, w, h);
        const ViewerImage reference = pinholeReference(v, scene, cam, w, h);
        const Difference diff = difference(emulated, reference);
        csv << viewer.x << "," << viewer.y << "," << viewer.z << "," << diff.meanAbs << ","
            << diff.p99 << "," << diff.max << "," << diff.coveredFraction << "\n";
        if (emulatedOut) *emulatedOut = emulated;
        if (referenceOut) *referenceOut = reference;
        return diff;
    };

    ViewerImage emulatedHat, referenceHat;
    for (double vx : {0.0, -120.0, -60.0, 60.0, 120.0}) {
        const Vec3 viewer{vx, kVirtualViewer.y, kVirtualViewer.z};
        const Difference diff =
            vx == 0 ? measure(viewer, &emulatedHat, &referenceHat) : measure(viewer);
        EXPECT_GT(diff.coveredFraction, 0.999) << "Vx " << vx;
        EXPECT_LE(diff.meanAbs, kMatchMeanAbs) << "Vx " << vx;
        EXPECT_LE(diff.p99, kMatchP99) << "Vx " << vx;
        EXPECT_LE(diff.max, kMatchMax) << "Vx " << vx;
    }
    // Away from V^'s height and distance the vertical projective error shows: the same metric
    // then reports far more than the tolerance (the match above is not a loose metric).
    ViewerImage emulatedLow, referenceLow;
    const Difference low = measure({0, -300, 900}, &emulatedLow, &referenceLow);
    EXPECT_GT(low.p99, 10 * kMatchP99);
    const Difference near = measure({0, 0, 600});
    EXPECT_GT(near.p99, 2 * kMatchP99);
    EXPECT_GT(near.max, 2 * kMatchMax);

    // Figure: reference | emulated | 8x difference, at V^ and at (0, -300, 900).
    cv::Mat top, bottom, all;
    cv::hconcat(std::vector<cv::Mat>{toMat(referenceHat), toMat(emulatedHat),
                                     diffMat(emulatedHat, referenceHat, 8)},
                top);
    cv::hconcat(std::vector<cv::Mat>{toMat(referenceLow), toMat(emulatedLow),
                                     diffMat(emulatedLow, referenceLow, 8)},
                bottom);
    cv::vconcat(top, bottom, all);
    cv::imwrite((reportDir() / "views.png").string(), all);
}

TEST(DisplayEmulator, ProjectiveErrorFollowsAgus2009Eq3And4) {
    const display::DisplayModel d = holovizio();
    // A small marker at the object region's farthest point (Agus et al. 2009 4.3).
    const raycast::DenseVolume v =
        blobVolume({{kFarthestPoint, 4, 1}}, kFarthestPoint - Vec3{20, 20, 20},
                   kFarthestPoint + Vec3{20, 20, 20}, 1.0);
    const display::Scene scene = xrayScene(12);
    const ScreenEmulator em(d.lightField, throughDvi(d, 12, renderProjectors(d, v, scene)));

    struct Row {
        Vec3 viewer;
        double predicted, measured, dx;
    };
    std::vector<Row> rows;
    std::ofstream csv(reportDir() / "projective-error.csv");
    csv << "vx_mm,vy_mm,vz_mm,predicted_dSy_mm,measured_dSy_mm,emulated_Sy_mm,pinhole_Sy_mm,"
           "eq3_Sy_hat_mm,eq4_Sy_mm,measured_dSx_mm\n";
    const double syHat = screenY(kVirtualViewer, kFarthestPoint);
    std::vector<Vec3> viewers;
    for (double vz : {500.0, 600.0, 700.0, 775.0, 850.0, 925.0, 1000.0, 1100.0, 1200.0, 1300.0,
                      1449.0, 1600.0, 1800.0})
        viewers.push_back({0, 0, vz});
    for (double vy : {-300.0, -155.0, -75.0, 75.0, 155.0})
        for (double vz : {775.0, 900.0, 1449.0}) viewers.push_back({0, vy, vz});
    viewers.push_back({100, 0, 1000});
    viewers.push_back({-80, -150, 800});
    for (const Vec3 viewer : viewers) {
        // Look at the marker from the viewer with 120 mm of screen in view, enough for the
        // largest shift (50 mm).
        const Vec3 target{0, syHat, 0};
        const display::Camera cam = viewerCamera(viewer, target, 60);
        const int n = 320;
        const Vec3 emulated = screenCentroid(em.view(cam, n, n), cam);
        const Vec3 pinhole = screenCentroid(pinholeReference(v, scene, cam, n, n), cam);
        const double sy = screenY(viewer, kFarthestPoint);
        Row r{viewer, syHat - sy, emulated.y - pinhole.y, emulated.x - pinhole.x};
        rows.push_back(r);
        csv << viewer.x << "," << viewer.y << "," << viewer.z << "," << r.predicted << ","
            << r.measured << "," << emulated.y << "," << pinhole.y << "," << syHat << "," << sy
            << "," << r.dx << "\n";
        // The screen shows the marker at eq. 3's height whoever looks; a pinhole at eq. 4's.
        EXPECT_NEAR(r.measured, r.predicted, kShiftAbsMm + kShiftRel * std::abs(r.predicted))
            << "V " << viewer.x << "," << viewer.y << "," << viewer.z;
        // Horizontally the screen is exact for every viewer (horizontal parallax).
        EXPECT_NEAR(r.dx, 0, kShiftAbsMm) << "V " << viewer.x << "," << viewer.y << "," << viewer.z;
    }
    // The trend at standard height: zero at V^z, growing on both sides, and the seed's user
    // area bounds (775 and 1449 mm) sit at the 5.55 mm pointing bound.
    auto at = [&](double vy, double vz) {
        for (const Row& r : rows)
            if (r.viewer.x == 0 && r.viewer.y == vy && r.viewer.z == vz) return r.measured;
        throw std::logic_error("no such viewer");
    };
    EXPECT_NEAR(at(0, 1000), 0, kShiftAbsMm);
    const std::vector<double> closer{1000, 925, 850, 775, 700, 600, 500};
    for (std::size_t i = 1; i < closer.size(); ++i)
        EXPECT_GT(std::abs(at(0, closer[i])), std::abs(at(0, closer[i - 1])));
    const std::vector<double> farther{1000, 1100, 1200, 1300, 1449, 1600, 1800};
    for (std::size_t i = 1; i < farther.size(); ++i)
        EXPECT_GT(std::abs(at(0, farther[i])), std::abs(at(0, farther[i - 1])));
    EXPECT_NEAR(std::abs(at(0, 775)), kPointingBoundMm, 0.35);
    EXPECT_NEAR(std::abs(at(0, 1449)), kPointingBoundMm, 0.35);

    // Figure: |dSy| against Vz at standard height, eq. 3-4 (line) and measured (dots).
    const int W = 640, H = 400, ml = 50, mb = 40;
    cv::Mat fig(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
    auto px = [&](double vz) { return ml + int((vz - 400) / (1900 - 400) * (W - ml - 20)); };
    auto py = [&](double e) { return H - mb - int(e / 25.0 * (H - mb - 20)); };
    cv::line(fig, {ml, H - mb}, {W - 20, H - mb}, cv::Scalar(0, 0, 0));
    cv::line(fig, {ml, H - mb}, {ml, 20}, cv::Scalar(0, 0, 0));
    cv::line(fig, {ml, py(kPointingBoundMm)}, {W - 20, py(kPointingBoundMm)},
             cv::Scalar(160, 160, 160));
    for (double vz = 450; vz < 1900; vz += 5) {
        const double a = std::abs(syHat - screenY({0, 0, vz}, kFarthestPoint));
        const double b = std::abs(syHat - screenY({0, 0, vz + 5}, kFarthestPoint));
        cv::line(fig, {px(vz), py(a)}, {px(vz + 5), py(b)}, cv::Scalar(200, 80, 0), 2);
    }
    for (const Row& r : rows)
        if (r.viewer.x == 0 && r.viewer.y == 0)
            cv::circle(fig, {px(r.viewer.z), py(std::abs(r.measured))}, 4, cv::Scalar(0, 0, 220),
                       -1);
    cv::putText(fig, "|dSy| mm vs Vz mm (Vy=0): eq.3-4 line, emulator dots, 5.55 mm bound",
                {ml, 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
    for (int vz = 500; vz <= 1800; vz += 250)
        cv::putText(fig, std::to_string(vz), {px(vz) - 15, H - mb + 18}, cv::FONT_HERSHEY_SIMPLEX,
                    0.4, cv::Scalar(0, 0, 0));
    for (int e = 0; e <= 25; e += 5)
        cv::putText(fig, std::to_string(e), {ml - 25, py(e) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    cv::Scalar(0, 0, 0));
    cv::imwrite((reportDir() / "projective-error.png").string(), fig);
}
