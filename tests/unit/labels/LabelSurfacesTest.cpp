/// @brief Label surfaces through a real store: a ball's radius, what the opening removes, no
/// crack between touching objects, and coarser levels.
#include "MemoryVolume.h"
#include "TestData.h"
#include "labels/LabelSurfaces.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/brick/StoreVerifier.h"
#include "lightbox/brick/SurfaceChannel.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>

using namespace lightbox;

namespace {

using Vec = std::array<double, 3>;

/// The trilinear interpolation of one label's stored distances at a point in voxel
/// coordinates of a level, read through BrickStoreReader::labelSurface.
class SurfaceField {
public:
    SurfaceField(const brick::BrickStoreReader& r, std::uint32_t label, int level)
        : r_(r), label_(label), level_(level) {}

    /// Distance in voxels of the level (negative inside); +band beyond the volume's bricks.
    double at(const Vec& p) {
        const int B = r_.layout().brickSize();
        const auto& grid = r_.layout().level(level_).grid;
        std::int64_t base[3], b[3];
        double f[3];
        for (int a = 0; a < 3; ++a) {
            base[a] = static_cast<std::int64_t>(std::floor(p[a]));
            f[a] = p[a] - static_cast<double>(base[a]);
            b[a] = base[a] < 0 ? 0 : std::min<std::int64_t>(base[a] / B, grid[a] - 1);
            if (base[a] < b[a] * B - 1 || base[a] + 1 > b[a] * B + B) return brick::kSurfaceBandVoxels;
        }
        const auto& s = brick_(b);
        const int n = B + 2;
        double v = 0;
        for (int k = 0; k < 8; ++k) {
            std::int64_t l[3];
            double w = 1;
            for (int a = 0; a < 3; ++a) {
                const int o = k >> a & 1;
                l[a] = base[a] + o - b[a] * B + 1;
                w *= o ? f[a] : 1 - f[a];
            }
            v += w * s[static_cast<std::size_t>((l[2] * n + l[1]) * n + l[0])];
        }
        return v;
    }

    /// First zero crossing along c + t u for t in (t0, t1), refined by bisection; NaN if none.
    double crossing(const Vec& c, const Vec& u, double t0, double t1) {
        const auto p = [&](double t) { return Vec{c[0] + t * u[0], c[1] + t * u[1], c[2] + t * u[2]}; };
        double prev = at(p(t0));
        for (double t = t0 + 0.05; t <= t1; t += 0.05) {
            const double cur = at(p(t));
            if ((prev < 0) != (cur < 0)) {
                double lo = t - 0.05, hi = t;
                for (int i = 0; i < 40; ++i) {
                    const double mid = 0.5 * (lo + hi);
                    ((at(p(mid)) < 0) == (prev < 0) ? lo : hi) = mid;
                }
                return 0.5 * (lo + hi);
            }
            prev = cur;
        }
        return std::nan("");
    }

private:
    const std::vector<float>& brick_(const std::int64_t* b) {
        const auto idx = r_.findNode(level_, std::uint32_t(b[0]), std::uint32_t(b[1]), std::uint32_t(b[2]));
        if (!idx) throw std::runtime_error("missing brick");
        auto& s = cache_[*idx];
        if (s.empty()) {
            s.resize(r_.layout().voxelsPerBrick());
            r_.labelSurface(*idx, label_, s);
        }
        return s;
    }
    const brick::BrickStoreReader& r_;
    std::uint32_t label_;
    int level_;
    std::map<std::uint32_t, std::vector<float>> cache_;
};

std::vector<Vec> sphereDirections(int count) {
    std::vector<Vec> d;
    const double golden = M_PI * (3 - std::sqrt(5.0));
    for (int i = 0; i < count; ++i) {
        const double z = 1 - 2 * (i + 0.5) / count, r = std::sqrt(1 - z * z);
        d.push_back({r * std::cos(golden * i), r * std::sin(golden * i), z});
    }
    return d;
}

class LabelSurfacesTest : public ::testing::Test {
protected:
    void SetUp() override { dir_ = test::scratchDir("label-surfaces"); }
    void TearDown() override { std::filesystem::remove_all(dir_); }

    /// Ingests a flat volume with these labels (through the real builder and surfaces).
    brick::BrickStoreReader& ingest(brick::Index3 dims, const std::function<std::uint16_t(int, int, int)>& f,
                                    double opening, labels::SurfaceBuildStats* stats = nullptr) {
        volume::VolumeInfo info;
        info.geometry.dims = dims;
        info.scalarType = brick::ScalarType::UInt8;
        info.sourceFormat = "memory";
        test::MemoryVolume vol(info, [](int, int, int) { return 10.0; });
        test::MemoryLabels lab(info.geometry, f, {{1, {"one", {255, 0, 0}}}, {2, {"two", {0, 255, 0}}}});
        octree::OctreeBuildOptions opt;
        opt.brickSize = 16;
        opt.gradients = false;
        labels::SurfaceBuildOptions so;
        so.openingRadiusVoxels = opening;
        so.levelCount = brick::OctreeLayout(dims, opt.brickSize).levelCount();
        const auto surfaces = labels::buildLabelSurfaces(lab, so, stats);
        const auto path = dir_ / ("s" + std::to_string(stores_.size()) + ".lbx");
        octree::buildOctree(vol, &lab, path, opt, surfaces.get());
        stores_.push_back(std::make_unique<brick::BrickStoreReader>(path));
        return *stores_.back();
    }

    std::filesystem::path dir_;
    std::vector<std::unique_ptr<brick::BrickStoreReader>> stores_;
};

TEST_F(LabelSurfacesTest, BallKeepsItsRadiusAtEveryDirectionAndAtTheCoarserLevel) {
    const Vec c{20.4, 19.7, 21.1};
    for (double R : {4.6, 6.3, 9.0}) {
        const auto& r = ingest({42, 40, 44}, [&](int x, int y, int z) -> std::uint16_t {
            return std::hypot(x - c[0], y - c[1], z - c[2]) <= R ? 1 : 0;
        }, 2.0);
        ASSERT_TRUE(r.metadata().hasSurfaces);
        ASSERT_EQ(r.metadata().surfaceLabels, std::vector<std::uint32_t>{1});
        EXPECT_EQ(r.metadata().surfaceOpeningVoxels, 2.0);
        EXPECT_TRUE(brick::verifyStore(r).problems.empty());
        SurfaceField level0(r, 1, 0);
        double worst = 0, lo = 1e9, hi = -1e9, mean = 0;
        for (const auto& u : sphereDirections(300)) {
            const double t = level0.crossing(c, u, 0, R + 3);
            ASSERT_FALSE(std::isnan(t)) << "R " << R;
            worst = std::max(worst, std::abs(t - R));
            lo = std::min(lo, t - R), hi = std::max(hi, t - R), mean += (t - R) / 300;
        }
        // The opening touches the staircase's inner corners: the surface sits a little inside.
        EXPECT_LT(mean, 0.0);
        EXPECT_GT(mean, -0.45);
        // Within half a voxel from R = 3n on; closer to n the opening pulls it in further
        // (FORMAT.md, the surface channel).
        EXPECT_LE(worst, R >= 3 * 2.0 ? 0.5 : 0.7) << "R " << R;
        // Level 1: voxel v is centred on level-0 point 2v + 0.5, so the ball's centre is at
        // (c - 0.5) / 2 and its radius R / 2, in level-1 voxels.
        SurfaceField level1(r, 1, 1);
        const Vec c1{(c[0] - 0.5) / 2, (c[1] - 0.5) / 2, (c[2] - 0.5) / 2};
        double worst1 = 0;
        for (const auto& u : sphereDirections(100)) {
            const double t = level1.crossing(c1, u, 0, R / 2 + 3);
            ASSERT_FALSE(std::isnan(t));
            worst1 = std::max(worst1, std::abs(t - R / 2));
        }
        EXPECT_LE(worst1, R >= 3 * 2.0 ? 0.5 : 0.7) << "R " << R;
        std::printf("ball R %.1f: radial error %.3f .. %.3f, mean %.3f voxels; largest at level 1 %.3f\n",
                    R, lo, hi, mean, worst1);
    }
}

TEST_F(LabelSurfacesTest, PartsThinnerThanTwiceTheRadiusVanish) {
    // Label 1: a slab 3 voxels thick (< 2n = 4) alone. Label 2: a slab 7 voxels thick with a
    // fin 2 voxels thick sticking out of it.
    const auto& r = ingest({40, 40, 40}, [](int x, int y, int z) -> std::uint16_t {
        if (y >= 5 && y <= 35 && z >= 5 && z <= 35) {
            if (x >= 4 && x <= 6) return 1;
            if (x >= 20 && x <= 26) return 2;
            if (x > 26 && x <= 36 && y >= 19 && y <= 20) return 2;  // the fin
        }
        return 0;
    }, 2.0);
    EXPECT_EQ(r.metadata().surfaceLabels, std::vector<std::uint32_t>{2});
    std::vector<float> s(r.layout().voxelsPerBrick());
    for (std::uint32_t i = 0; i < r.nodes().size(); ++i) {
        EXPECT_FALSE(r.labelSurface(i, 1, s)) << "node " << i;
        for (float v : s) ASSERT_EQ(v, brick::kSurfaceBandVoxels);
    }
    SurfaceField f(r, 2, 0);
    // The thick slab keeps its faces half a voxel outside its outer voxel centres.
    const double front = f.crossing({10, 12, 12}, {1, 0, 0}, 0, 23);
    const double back = f.crossing({30, 12, 12}, {-1, 0, 0}, 0, 10);
    EXPECT_NEAR(front, 19.5 - 10, 0.1);
    EXPECT_NEAR(30 - back, 26.5, 0.1);
    // The fin is gone: its centre line lies outside, well away from the slab.
    for (double x = 30; x <= 36; x += 0.5) EXPECT_GT(f.at({x, 19.5, 20}), 0.5) << "x " << x;
}

TEST_F(LabelSurfacesTest, TouchingObjectsLeaveNoCrack) {
    // A ball (label 1) inside a shell (label 2) that touches it everywhere, and two boxes side
    // by side; each point near a contact lies inside or on at least one of the two surfaces.
    const Vec c{21.3, 20.6, 20.2};
    const auto& r = ingest({44, 42, 42}, [&](int x, int y, int z) -> std::uint16_t {
        const double d = std::hypot(x - c[0], y - c[1], z - c[2]);
        return d <= 7.2 ? 1 : d <= 13.5 ? 2 : 0;
    }, 2.0);
    SurfaceField one(r, 1, 0), two(r, 2, 0);
    double worstGap = -1e9, worstApart = 0;
    for (const auto& u : sphereDirections(200)) {
        const double t1 = one.crossing(c, u, 0, 12);
        const double t2 = two.crossing(c, u, 0, 12);  // the shell's inner surface
        ASSERT_FALSE(std::isnan(t1) || std::isnan(t2));
        worstApart = std::max(worstApart, std::abs(t1 - t2));
        for (double t = 4; t <= 10; t += 0.02) {
            const Vec p{c[0] + t * u[0], c[1] + t * u[1], c[2] + t * u[2]};
            worstGap = std::max(worstGap, std::min(one.at(p), two.at(p)));
        }
    }
    std::printf("ball in shell: surfaces apart by %.3f voxels at most, gap %.3f\n", worstApart,
                worstGap);
    EXPECT_LE(worstApart, 0.1);
    EXPECT_LE(worstGap, 0.05);

    const auto& boxes = ingest({40, 36, 36}, [](int x, int y, int z) -> std::uint16_t {
        if (y < 6 || y > 29 || z < 6 || z > 29) return 0;
        return x >= 6 && x <= 19 ? 1 : x >= 20 && x <= 33 ? 2 : 0;
    }, 2.0);
    SurfaceField left(boxes, 1, 0), right(boxes, 2, 0);
    double gap = -1e9;
    for (double y = 10; y <= 26; y += 0.7)
        for (double z = 10; z <= 26; z += 0.9) {
            EXPECT_NEAR(left.crossing({10, y, z}, {1, 0, 0}, 0, 20), 9.5, 0.05) << y << " " << z;
            EXPECT_NEAR(right.crossing({30, y, z}, {-1, 0, 0}, 0, 20), 10.5, 0.05);
            for (double x = 17; x <= 22; x += 0.02) gap = std::max(gap, std::min(left.at({x, y, z}), right.at({x, y, z})));
        }
    EXPECT_LE(gap, 0.05);
}

TEST_F(LabelSurfacesTest, NoOpeningKeepsTheMaskSurfaceAndStatsCountTheGrids) {
    labels::SurfaceBuildStats stats;
    const auto& r = ingest({24, 24, 24}, [](int x, int y, int z) -> std::uint16_t {
        return x >= 8 && x <= 9 && y >= 4 && y <= 19 && z >= 4 && z <= 19 ? 1 : 0;  // 2 thick
    }, 0.0, &stats);
    EXPECT_EQ(stats.labelsSeen, 1);
    EXPECT_EQ(stats.labelsKept, 1);
    EXPECT_GT(stats.gridBytes, 0u);
    SurfaceField f(r, 1, 0);
    EXPECT_NEAR(f.crossing({4, 12, 12}, {1, 0, 0}, 0, 10), 3.5, 0.05);
    EXPECT_NEAR(f.at({8.5, 12, 12}), -0.5, 0.05);  // between the two centres, each 1/2 inside
}

TEST_F(LabelSurfacesTest, MemoryLimitBelowTheGridsIsRefused) {
    volume::VolumeInfo info;
    info.geometry.dims = {32, 32, 32};
    test::MemoryLabels lab(info.geometry, [](int x, int, int) -> std::uint16_t { return x > 5 ? 1 : 0; }, {});
    labels::SurfaceBuildOptions so;
    so.memoryLimit = 1000;
    EXPECT_THROW(labels::buildLabelSurfaces(lab, so), volume::InputError);
    so.openingRadiusVoxels = -1;
    so.memoryLimit = 0;
    EXPECT_THROW(labels::buildLabelSurfaces(lab, so), volume::InputError);
}

}  // namespace
