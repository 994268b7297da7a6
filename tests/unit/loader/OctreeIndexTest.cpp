/// @brief The octree index against brute force over random mixed-level partitions: point
/// location, ropes and the stackless walk (the shader's algorithm, in double precision).
#include "MemoryVolume.h"
#include "TestData.h"

#include "lightbox/loader/OctreeIndex.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>

using namespace lightbox;
using namespace lightbox::loader;
using display::Vec3;

namespace {

double comp(const Vec3& v, int a) { return a == 0 ? v.x : (a == 1 ? v.y : v.z); }

class OctreeIndexTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = test::scratchDir("octree-index");
        volume::VolumeInfo info;
        info.geometry.dims = {75, 50, 33};  // not multiples of the brick: partial bricks
        info.geometry.spacing = {1, 1, 1};
        info.scalarType = brick::ScalarType::UInt8;
        info.sourceFormat = "memory";
        test::MemoryVolume vol(info, [](int x, int y, int z) { return (x + 2 * y + 3 * z) & 255; });
        octree::OctreeBuildOptions o;
        o.brickSize = 16;
        o.gradients = false;
        octree::buildOctree(vol, nullptr, dir_ / "v.lbx", o);
        store_ = std::make_unique<brick::BrickStoreReader>(dir_ / "v.lbx");
    }
    static void TearDownTestSuite() {
        store_.reset();
        std::filesystem::remove_all(dir_);
    }

    /// A random partition: each node is refined with probability p (if it has children).
    static WorkingSet randomPartition(std::mt19937& rng, double p) {
        WorkingSet ws;
        std::bernoulli_distribution refine(p);
        std::vector<std::uint32_t> open{store_->rootIndex()};
        while (!open.empty()) {
            const std::uint32_t n = open.back();
            open.pop_back();
            const auto& r = store_->nodes()[n];
            ws.resident.push_back({n, r.level, false});
            if (r.childMask != 0 && refine(rng)) {
                for (int c = 0, k = 0; c < 8; ++c)
                    if (r.childMask & (1 << c)) open.push_back(r.firstChild + k++);
            } else {
                ws.resident.back().leaf = true;
                ws.leaves.push_back({n, LeafState::Wanted, r.level, 1});
            }
        }
        return ws;
    }

    /// Brute force: the leaf whose half-open box holds p (the volume's upper faces closed).
    static std::uint32_t bruteLeaf(const WorkingSet& ws, Vec3 p) {
        const auto& d = store_->metadata().geometry.dims;
        const int b = store_->layout().brickSize();
        for (const auto& l : ws.leaves) {
            const auto& r = store_->nodes()[l.node];
            bool in = true;
            for (int a = 0; a < 3; ++a) {
                const double lo = double(std::int64_t(r.brick[a]) * (b << r.level)) - 0.5;
                const double hiRaw = double(std::int64_t(r.brick[a] + 1) * (b << r.level));
                const double hi = std::min(hiRaw, double(d[a])) - 0.5;
                const double x = comp(p, a);
                in = in && x >= lo && (x < hi || (hi == double(d[a]) - 0.5 && x <= hi));
            }
            if (in) return l.node;
        }
        ADD_FAILURE() << "no leaf holds the point";
        return ~0u;
    }

    static inline std::filesystem::path dir_;
    static inline std::unique_ptr<brick::BrickStoreReader> store_;
};

}  // namespace

TEST_F(OctreeIndexTest, LocatesRandomPointsInTheSameLeafAsBruteForce) {
    std::mt19937 rng(11);
    const auto& d = store_->metadata().geometry.dims;
    std::uniform_real_distribution<double> ux(-0.5, d[0] - 0.5), uy(-0.5, d[1] - 0.5),
        uz(-0.5, d[2] - 0.5);
    for (double p : {0.0, 0.4, 0.8, 1.0}) {
        const WorkingSet ws = randomPartition(rng, p);
        const auto ix = OctreeIndex::build(*store_, ws, [](const SelectionLeaf& l) {
            return int(l.node % 7) - 1;
        });
        for (int k = 0; k < 3000; ++k) {
            Vec3 q{ux(rng), uy(rng), uz(rng)};
            if (k % 5 == 0)  // on brick faces
                q.x = std::min(std::round(q.x / 16) * 16, double(d[0])) - 0.5;
            if (k % 7 == 0) q.y = double(d[1]) - 0.5;                 // on the volume's face
            const int e = ix.locate(q);
            const auto& entry = ix.entries()[std::size_t(e)];
            ASSERT_EQ(entry.flags & index_layout::LB_INDEX_FLAG_OUTSIDE, 0);
            ASSERT_EQ(std::uint32_t(entry.node), bruteLeaf(ws, q));
            EXPECT_EQ(entry.slot, int(entry.node % 7) - 1);
        }
    }
}

TEST_F(OctreeIndexTest, RopesPointAcrossTheFaceToTheSameLevelOrACoarserLeaf) {
    std::mt19937 rng(5);
    const WorkingSet ws = randomPartition(rng, 0.6);
    const auto ix = OctreeIndex::build(*store_, ws, [](const SelectionLeaf&) { return 0; });
    int ropes = 0;
    for (int e = 0; e < int(ix.entries().size()); ++e) {
        const auto& en = ix.entries()[std::size_t(e)];
        // Texel 0's packed coordinates (what the caster's walk reads) are the brick's.
        EXPECT_EQ(en.packedBrick & 1023, en.brick[0]);
        EXPECT_EQ(en.packedBrick >> 10 & 1023, en.brick[1]);
        EXPECT_EQ(en.packedBrick >> 20 & 1023, en.brick[2]);
        if (en.flags & index_layout::LB_INDEX_FLAG_OUTSIDE) continue;
        Vec3 lo, hi;
        ix.box(e, lo, hi);
        for (int f = 0; f < 6; ++f) {
            const int a = f / 2;
            const int n = en.neighbours[std::size_t(f)];
            const double face = (f & 1) ? comp(hi, a) : comp(lo, a);
            const auto& d = store_->metadata().geometry.dims;
            if (face == -0.5 || face == double(d[a]) - 0.5) {
                EXPECT_EQ(n, -1);
                continue;
            }
            ASSERT_GE(n, 0);
            ++ropes;
            const auto& nb = ix.entries()[std::size_t(n)];
            Vec3 nlo, nhi;
            ix.box(n, nlo, nhi);
            // It lies across the face and covers the face's whole extent.
            EXPECT_EQ((f & 1) ? comp(nlo, a) : comp(nhi, a), face);
            for (int b = 0; b < 3; ++b)
                if (b != a) {
                    EXPECT_LE(comp(nlo, b), comp(lo, b));
                    EXPECT_GE(comp(nhi, b), comp(hi, b));
                }
            EXPECT_TRUE(nb.level == en.level || (nb.level > en.level && nb.firstChild < 0));
        }
    }
    EXPECT_GT(ropes, 100);
}

TEST_F(OctreeIndexTest, WalkVisitsTheLeavesOfARayInOrderWithoutGapsOrStack) {
    std::mt19937 rng(3);
    const auto& d = store_->metadata().geometry.dims;
    const Vec3 hiBox{d[0] - 0.5, d[1] - 0.5, d[2] - 0.5};
    std::uniform_real_distribution<double> u(0, 1), n(-1, 1);
    int rays = 0, visits = 0;
    for (double p : {0.3, 0.7, 1.0}) {
        const WorkingSet ws = randomPartition(rng, p);
        const auto ix = OctreeIndex::build(*store_, ws, [](const SelectionLeaf&) { return 0; });
        for (int k = 0; k < 2000; ++k) {
            const Vec3 a{-0.5 + u(rng) * (hiBox.x + 0.5), -0.5 + u(rng) * (hiBox.y + 0.5),
                         -0.5 + u(rng) * (hiBox.z + 0.5)};
            Vec3 dir{n(rng), n(rng), n(rng)};
            // Axis-parallel rays, rays lying in brick faces and on the volume's faces.
            if (k % 4 == 1) dir = {0, 0, k % 8 == 1 ? 1.0 : -1.0};
            Vec3 o = a;
            if (k % 4 == 2) {
                dir.y = 0;
                o.y = 15.5;
            }
            if (k % 4 == 3) {
                dir.x = 0;
                o.x = hiBox.x;
            }
            if (display::length(dir) == 0) continue;
            // Clip the line to the box by brute-force sampling of a long span.
            double t0 = 1e300, t1 = -1e300;
            for (int s = -4000; s <= 4000; ++s) {
                const double t = s * 0.05;
                const Vec3 q = o + dir * t;
                if (q.x >= -0.5 && q.y >= -0.5 && q.z >= -0.5 && q.x <= hiBox.x &&
                    q.y <= hiBox.y && q.z <= hiBox.z) {
                    t0 = std::min(t0, t);
                    t1 = std::max(t1, t);
                }
            }
            if (t0 > t1) continue;
            ++rays;
            double last = t0;
            ix.walk(o, dir, t0, t1, [&](int e, double ta, double tb) {
                ++visits;
                EXPECT_DOUBLE_EQ(ta, last);
                EXPECT_GE(tb, ta);
                last = tb;
                const auto& en = ix.entries()[std::size_t(e)];
                EXPECT_EQ(en.flags & index_layout::LB_INDEX_FLAG_OUTSIDE, 0);
                if (tb - ta > 1e-7) {
                    EXPECT_EQ(std::uint32_t(en.node), bruteLeaf(ws, o + dir * (0.5 * (ta + tb))))
                        << "ray " << k;
                }
            });
            EXPECT_NEAR(last, t1, 1e-9) << "ray " << k;
        }
    }
    EXPECT_GT(rays, 5000);
    EXPECT_GT(visits, rays);
}
