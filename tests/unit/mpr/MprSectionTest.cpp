/// @brief MPR sections against `lightbox-ingest extract` resampled independently, out-of-core
/// reads, and the frustum cut against a brute-force scan of the view cone.
#include "MemoryVolume.h"
#include "NiftiReference.h"
#include "Subprocess.h"
#include "TestData.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/mpr/SectionGeometry.h"
#include "lightbox/mpr/SectionRenderer.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <mutex>
#include <set>

using namespace lightbox;
using display::Vec3;

namespace {

/// Rotation about a unit axis by an angle (Rodrigues), row-major.
std::array<double, 9> rotation(Vec3 k, double angle) {
    k = display::normalize(k);
    const double c = std::cos(angle), s = std::sin(angle), t = 1 - c;
    return {t * k.x * k.x + c,       t * k.x * k.y - s * k.z, t * k.x * k.z + s * k.y,
            t * k.x * k.y + s * k.z, t * k.y * k.y + c,       t * k.y * k.z - s * k.x,
            t * k.x * k.z - s * k.y, t * k.y * k.z + s * k.x, t * k.z * k.z + c};
}
Vec3 rotateBy(const std::array<double, 9>& r, Vec3 a) {
    return {r[0] * a.x + r[1] * a.y + r[2] * a.z, r[3] * a.x + r[4] * a.y + r[5] * a.z,
            r[6] * a.x + r[7] * a.y + r[8] * a.z};
}

class MprTest : public ::testing::Test {
protected:
    void SetUp() override { dir_ = test::scratchDir("mpr"); }
    void TearDown() override { std::filesystem::remove_all(dir_); }
    std::filesystem::path dir_;
};

TEST_F(MprTest, SectionsEqualTheExtractedLevelZeroResampledOnThePlane) {
    // An oblique, anisotropic int16 grid with a rescale, a smooth field and two labels.
    volume::VolumeInfo info;
    info.geometry.dims = {45, 38, 29};
    info.geometry.spacing = {0.8, 0.9, 1.7};
    info.geometry.origin = {-20, 14, 3};
    const auto d = rotation({0.3, -0.2, 1}, 0.35);
    info.geometry.direction = d;
    info.scalarType = brick::ScalarType::Int16;
    info.rescaleSlope = 0.5;
    info.rescaleIntercept = -100;
    info.sourceFormat = "memory";
    test::MemoryVolume vol(info, [](int x, int y, int z) {
        return std::round(800 * std::sin(0.21 * x) * std::cos(0.17 * y) + 30 * z - 40 * std::cos(0.4 * x * y / 9.0));
    });
    test::MemoryLabels labels(info.geometry, [](int x, int y, int z) -> std::uint16_t {
        return std::hypot(x - 22, y - 19, (z - 14) * 2.0) < 9 ? 1 : (x > 36 ? 2 : 0);
    }, {{1, {"lesion", {250, 40, 40}}}, {2, {"bone", {240, 240, 200}}}});
    octree::OctreeBuildOptions opt;
    opt.brickSize = 16;
    opt.gradients = false;
    const auto store = dir_ / "obl.lbx";
    octree::buildOctree(vol, &labels, store, opt);
    const auto nii = dir_ / "level0.nii";
    const auto ex = test::runProcess({(test::binDir() / "lightbox-ingest").string(), "extract",
                                      store.string(), "--level", "0", "-o", nii.string()});
    ASSERT_EQ(ex.exitCode, 0) << ex.err;
    const test::NiftiReference ref(nii);

    // Out of core: a remote reader over the same file records every blob it is asked for.
    const brick::BrickStoreReader file(store);
    std::mutex mu;
    std::set<std::uint32_t> fetched;
    const brick::BrickStoreReader remote(file.skeleton(), [&](std::uint32_t node, brick::Channel c) {
        std::lock_guard lock(mu);
        if (c == brick::Channel::Scalar) fetched.insert(node);
        const auto b = file.storedBytes(node, c);
        return std::vector<std::byte>(b.begin(), b.end());
    });
    const mpr::SectionSampler sampler(remote);
    const Vec3 tip = [&] {
        const auto p = info.geometry.voxelToPatient({21.3, 17.6, 13.2});
        return Vec3{p[0], p[1], p[2]};
    }();
    std::size_t level0Bricks = 0;
    for (const auto& n : file.nodes()) level0Bricks += n.level == 0;

    for (const auto& turn : {rotation({0, 0, 1}, 0), rotation({1, 0.4, 0.2}, 0.6)}) {
        for (const auto& plane : mpr::sectionPlanes(tip, turn)) {
            fetched.clear();
            const mpr::SectionGrid grid{96, 80, 0.55};
            const auto s = sampler.sample(plane, grid);
            std::size_t inside = 0, labelled = 0;
            double worst = 0;
            for (int j = 0; j < grid.height; ++j)
                for (int i = 0; i < grid.width; ++i) {
                    // The reference: the pixel's patient position through the NIfTI's own
                    // affine (RAS, as VTK reads it) and a direct trilinear on its voxels.
                    const double a = (i - 0.5 * (grid.width - 1)) * grid.pixelMm;
                    const double b = (j - 0.5 * (grid.height - 1)) * grid.pixelMm;
                    const Vec3 p = plane.origin + plane.u * a + plane.v * b;
                    const auto ijk = ref.patientToVoxel({p.x, p.y, p.z});
                    const std::size_t k = std::size_t(j) * grid.width + i;
                    bool in = true;
                    for (int ax = 0; ax < 3; ++ax)
                        in = in && ijk[ax] >= -1e-9 && ijk[ax] <= double(ref.dims()[ax] - 1) + 1e-9;
                    // Pixels within rounding of the volume's outer centres may go either way.
                    bool edge = false;
                    for (int ax = 0; ax < 3; ++ax)
                        edge = edge || std::abs(ijk[ax]) < 1e-6 ||
                               std::abs(ijk[ax] - double(ref.dims()[ax] - 1)) < 1e-6;
                    if (edge) continue;
                    ASSERT_EQ(in, !std::isnan(s.value[k])) << mpr::sectionName(plane.kind) << " " << i << "," << j;
                    if (!in) continue;
                    ++inside;
                    std::int64_t base[3];
                    double f[3];
                    for (int ax = 0; ax < 3; ++ax) {
                        base[ax] = std::min<std::int64_t>(std::int64_t(std::floor(ijk[ax])), ref.dims()[ax] - 2);
                        f[ax] = ijk[ax] - double(base[ax]);
                    }
                    double v = 0;
                    for (int c = 0; c < 8; ++c) {
                        const int o[3] = {c & 1, c >> 1 & 1, c >> 2 & 1};
                        double w = 1;
                        for (int ax = 0; ax < 3; ++ax) w *= o[ax] ? f[ax] : 1 - f[ax];
                        v += w * ref.value(base[0] + o[0], base[1] + o[1], base[2] + o[2]);
                    }
                    worst = std::max(worst, std::abs(v - s.value[k]));
                    // The nearest voxel's label, from the volume the store was built from.
                    const int nx = int(std::lround(ijk[0])), ny = int(std::lround(ijk[1])), nz = int(std::lround(ijk[2]));
                    const bool tie = std::abs(f[0] - 0.5) < 1e-6 || std::abs(f[1] - 0.5) < 1e-6 ||
                                     std::abs(f[2] - 0.5) < 1e-6;
                    if (!tie) {
                        EXPECT_EQ(s.label[k], labels.at(nx, ny, nz)) << i << "," << j;
                        labelled += s.label[k] != 0;
                    }
                }
            EXPECT_GT(inside, std::size_t(grid.width * grid.height / 4)) << mpr::sectionName(plane.kind);
            EXPECT_GT(labelled, 50u);
            EXPECT_LE(worst, 2e-3) << mpr::sectionName(plane.kind);  // float output of ~1e3 values
            // Only bricks the plane passes through were read, and fewer than all of level 0.
            EXPECT_EQ(fetched.size(), s.bricksRead);
            EXPECT_LT(s.bricksRead, level0Bricks);
            const int B = file.layout().brickSize();
            for (const std::uint32_t node : fetched) {
                const auto& n = file.nodes()[node];
                ASSERT_EQ(n.level, 0);
                double lo = 1e300, hi = -1e300;  // signed distances of the brick's cell corners
                for (int c = 0; c < 8; ++c) {
                    const brick::Vec3d corner{double(n.brick[0] * B + (c & 1) * B),
                                              double(n.brick[1] * B + (c >> 1 & 1) * B),
                                              double(n.brick[2] * B + (c >> 2 & 1) * B)};
                    const auto w = info.geometry.voxelToPatient(corner);
                    const double sd = display::dot(Vec3{w[0], w[1], w[2]} - plane.origin, plane.normal());
                    lo = std::min(lo, sd);
                    hi = std::max(hi, sd);
                }
                EXPECT_TRUE(lo <= 1e-9 && hi >= -1e-9) << "brick " << node << " is off the plane";
            }
        }
    }
}

/// The view cone's half-angle, independently: march the lens model's radius up until it
/// reaches the image edge (1) or turns back (its fold), as SCENE.md describes.
double coneHalfAngle(double fovDeg, double k1, double k2) {
    const auto g = [&](double r) { return r * (1 + k1 * r * r + k2 * r * r * r * r); };
    const double h = 1e-6;
    double r = 0;
    while (g(r + h) < 1 && g(r + h) > g(r)) r += h;
    if (g(r + h) >= 1) r += h * (1 - g(r)) / (g(r + h) - g(r));
    return std::atan(r * std::tan(fovDeg * M_PI / 360));
}

TEST(FrustumCut, MatchesTheViewConeScannedDirectionByDirection) {
    const Vec3 tip{3, -7, 12};
    for (const auto& turn : {rotation({0, 0, 1}, 0), rotation({0.5, 1, -0.3}, 0.9)}) {
        const auto planes = mpr::sectionPlanes(tip, turn);
        for (double viewAngle : {0.0, 30.0, 70.0})
            for (double k1 : {0.0, -0.1, -0.3}) {  // -0.3 folds before the image edge
                mpr::EndoscopeView view;
                view.eye = tip;
                view.axis = {0.6, 0.25, -0.9};
                view.up = {0.1, -1, 0};
                view.fovDeg = 100;
                view.viewAngleDeg = viewAngle;
                view.k1 = k1;
                // The view direction, independently: the axis turned towards up about their normal.
                const Vec3 a = display::normalize(view.axis);
                const Vec3 side = display::normalize(display::cross(a, view.up));
                const Vec3 dir = rotateBy(rotation(side, viewAngle * M_PI / 180), a);
                const double alpha = coneHalfAngle(view.fovDeg, view.k1, view.k2);
                EXPECT_NEAR(display::dot(dir, view.viewDirection()), 1, 1e-12);
                EXPECT_NEAR(view.halfAngleRad(), alpha, 1e-6);  // the march's step
                for (const auto& plane : planes) {
                    const auto cut = mpr::frustumCut(plane, view);
                    int inside = 0;
                    for (int s = 0; s < 100000; ++s) {
                        const double t = 2 * M_PI * s / 100000;
                        const Vec3 w = plane.u * std::cos(t) + plane.v * std::sin(t);
                        const bool in = std::acos(std::clamp(display::dot(w, dir), -1.0, 1.0)) <= alpha;
                        inside += in;
                        if (!cut) {
                            EXPECT_FALSE(in);
                            continue;
                        }
                        double tt = t;
                        while (tt < cut->theta0) tt += 2 * M_PI;
                        while (tt > cut->theta0 + 2 * M_PI) tt -= 2 * M_PI;
                        const bool mine = tt <= cut->theta1;
                        // Directions within the scan's step of an edge may go either way.
                        const double margin = std::min(std::abs(tt - cut->theta0), std::abs(tt - cut->theta1));
                        if (margin > 1e-4) {
                            EXPECT_EQ(in, mine) << mpr::sectionName(plane.kind) << " t " << t;
                        }
                    }
                    if (cut) {
                        EXPECT_NEAR(cut->theta1 - cut->theta0, 2 * M_PI * inside / 100000, 2e-4);
                    }
                }
            }
    }
    // Where the plane holds the view direction, the wedge is the full cone angle about it.
    mpr::EndoscopeView view;
    view.eye = tip;
    view.axis = {1, 0, 0};
    view.up = {0, 1, 0};
    view.fovDeg = 90;
    const auto axial = mpr::sectionPlanes(tip)[0];  // u = +L, v = +P
    const auto cut = mpr::frustumCut(axial, view);
    ASSERT_TRUE(cut);
    EXPECT_NEAR(cut->theta0, -M_PI / 4, 1e-12);
    EXPECT_NEAR(cut->theta1, M_PI / 4, 1e-12);
    // Tilted 50 degrees out of the plane, beyond the 45 degree half-angle: only the apex.
    view.axis = {std::cos(50 * M_PI / 180), 0, std::sin(50 * M_PI / 180)};
    view.up = {0, 1, 0};
    EXPECT_FALSE(mpr::frustumCut(axial, view));
    // Tilted 30 degrees: cos(half) = cos(45) / cos(30) (spherical right triangle).
    view.axis = {std::cos(30 * M_PI / 180), 0, std::sin(30 * M_PI / 180)};
    const auto tilted = mpr::frustumCut(axial, view);
    ASSERT_TRUE(tilted);
    EXPECT_NEAR(tilted->theta1, std::acos(std::cos(M_PI / 4) / std::cos(M_PI / 6)), 1e-12);
}

TEST(SectionPlanes, AreOrthogonalThroughTheTipAndDrawTheirLinks) {
    const Vec3 tip{1, 2, 3};
    const auto planes = mpr::sectionPlanes(tip, rotation({1, 1, 0}, 0.4));
    for (const auto& p : planes) {
        EXPECT_NEAR(display::dot(p.u, p.v), 0, 1e-12);
        for (const auto& q : planes)
            if (&p != &q) {
                EXPECT_NEAR(std::abs(display::dot(p.normal(), q.normal())), 0, 1e-12);
            }
    }
    EXPECT_THROW(mpr::sectionPlanes(tip, {1, 0, 0, 0, 1, 0, 0, 0, -1}), std::invalid_argument);

    // Unrotated: in the axial section the coronal plane is the horizontal line through the tip,
    // the sagittal plane the vertical one.
    const auto flat = mpr::sectionPlanes(tip);
    mpr::SectionValues values;
    values.grid = {41, 41, 1.0};
    values.value.assign(41 * 41, 0.0f);
    values.label.assign(41 * 41, 0);
    mpr::EndoscopeView view;
    view.eye = tip;
    view.axis = {0, 0, 1};  // along the axial normal: the cone misses no section but the axial
    view.up = {0, -1, 0};
    brick::StoreMetadata meta;
    const auto img = mpr::drawSection(values, flat[0], flat, view, meta, {});
    const auto px = [&](int x, int y) {
        const auto* p = &img.rgb[(std::size_t(y) * 41 + x) * 3];
        return std::array<int, 3>{p[0], p[1], p[2]};
    };
    EXPECT_EQ(px(2, 20), (std::array<int, 3>{60, 200, 80}));   // coronal: green
    EXPECT_EQ(px(20, 2), (std::array<int, 3>{235, 210, 60}));  // sagittal: yellow
    EXPECT_EQ(px(23, 20), (std::array<int, 3>{255, 255, 255}));  // the tip's ring
    // Elsewhere only the grey of value 0 in the default window (level 40, width 400): 0.4.
    EXPECT_EQ(px(5, 5), (std::array<int, 3>{102, 102, 102}));
}

}  // namespace
