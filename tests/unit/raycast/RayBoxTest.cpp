/// @brief Box and half-space clipping against brute-force membership, including the cases slab
/// methods get wrong: axis-parallel rays, rays lying in a face, rays touching only an edge.
#include "lightbox/raycast/Ray.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace lightbox::raycast;

namespace {

const Vec3 kLo{0, 0, 0}, kHi{1, 2, 3};
const Interval kLine{-kInfinity, kInfinity};

bool inside(Vec3 p, Vec3 lo, Vec3 hi) {
    return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
}

void expectFinite(const Interval& iv) {
    EXPECT_FALSE(std::isnan(iv.t0));
    EXPECT_FALSE(std::isnan(iv.t1));
}

}  // namespace

TEST(RayBox, AxisParallelRays) {
    // Along z through the interior.
    Interval iv = clipToBox({0.5, 1, -5}, {0, 0, 1}, kLo, kHi, kLine);
    EXPECT_DOUBLE_EQ(iv.t0, 5);
    EXPECT_DOUBLE_EQ(iv.t1, 8);
    // Along z beside the box.
    iv = clipToBox({1.5, 1, -5}, {0, 0, 1}, kLo, kHi, kLine);
    expectFinite(iv);
    EXPECT_TRUE(iv.empty());
    // Along -x, starting inside (a camera inside the volume, ray from t = 0).
    iv = clipToBox({0.25, 1, 1}, {-1, 0, 0}, kLo, kHi, {0, kInfinity});
    EXPECT_DOUBLE_EQ(iv.t0, 0);
    EXPECT_DOUBLE_EQ(iv.t1, 0.25);
}

TEST(RayBox, RaysLyingInFacesAndAlongEdges) {
    // In the face x = 0 (0 * inf would be NaN in a naive slab test).
    Interval iv = clipToBox({0, 1, -5}, {0, 0, 1}, kLo, kHi, kLine);
    expectFinite(iv);
    EXPECT_DOUBLE_EQ(iv.t0, 5);
    EXPECT_DOUBLE_EQ(iv.t1, 8);
    // Along the edge x = 1, y = 2.
    iv = clipToBox({1, 2, 10}, {0, 0, -1}, kLo, kHi, kLine);
    expectFinite(iv);
    EXPECT_DOUBLE_EQ(iv.t0, 7);
    EXPECT_DOUBLE_EQ(iv.t1, 10);
    // Just outside the face: empty, not NaN.
    iv = clipToBox({-1e-300, 1, -5}, {0, 0, 1}, kLo, kHi, kLine);
    expectFinite(iv);
    EXPECT_TRUE(iv.empty());
}

TEST(RayBox, GrazingACornerGivesAPointOrNothing) {
    // The line y = x - 1 (z = 0.5) meets the box only at its edge x = 1, y = 0.
    const Vec3 d = normalize(Vec3{1, 1, 0});
    const Interval iv = clipToBox({0, -1, 0.5}, d, kLo, kHi, kLine);
    expectFinite(iv);
    if (!iv.empty()) {
        EXPECT_LT(iv.t1 - iv.t0, 1e-12);
        EXPECT_NEAR(iv.t0, std::sqrt(2.0), 1e-12);
    }
}

TEST(RayBox, RandomRaysMatchBruteForceMembership) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-3, 4);
    std::uniform_int_distribution<int> pick(0, 5);
    int hits = 0;
    for (int n = 0; n < 20000; ++n) {
        Vec3 o{u(rng), u(rng), u(rng)}, d{u(rng), u(rng), u(rng)};
        // Many rays get exact zero components or start exactly on a face plane.
        switch (pick(rng)) {
        case 0: d.x = 0; break;
        case 1: d.y = 0; d.z = 0; break;
        case 2: o.x = 0; d.x = 0; break;
        case 3: o.z = 3; d.z = 0; break;
        default: break;
        }
        if (length(d) == 0) continue;
        d = normalize(d);
        const Interval iv = clipToBox(o, d, kLo, kHi, kLine);
        expectFinite(iv);
        if (!iv.empty()) {
            ++hits;
            EXPECT_TRUE(inside(o + d * (0.5 * (iv.t0 + iv.t1)), {-1e-12, -1e-12, -1e-12},
                               {1 + 1e-12, 2 + 1e-12, 3 + 1e-12}));
        }
        // Points clearly outside the interval are outside the box, inside ones inside.
        for (double t = -12; t <= 12; t += 0.05) {
            const Vec3 p = o + d * t;
            const bool in = !iv.empty() && t >= iv.t0 - 1e-9 && t <= iv.t1 + 1e-9;
            const bool strictlyIn = !iv.empty() && t > iv.t0 + 1e-9 && t < iv.t1 - 1e-9;
            if (strictlyIn) {
                ASSERT_TRUE(inside(p, kLo, kHi)) << "t=" << t;
            }
            if (!in) {
                ASSERT_FALSE(inside(p, {1e-9, 1e-9, 1e-9}, {1 - 1e-9, 2 - 1e-9, 3 - 1e-9}));
            }
        }
    }
    EXPECT_GT(hits, 2000);
}

TEST(RayBox, HalfSpaces) {
    const Vec3 n{0, 0, 1};
    // Crossing the plane z = 2 (n.p - 2 >= 0 keeps z >= 2).
    Interval iv = clipToHalfSpace({0, 0, 0}, {0, 0, 1}, n, -2, kLine);
    EXPECT_DOUBLE_EQ(iv.t0, 2);
    EXPECT_TRUE(std::isinf(iv.t1));
    // Parallel to the plane, on the kept side and on the other.
    iv = clipToHalfSpace({0, 0, 3}, {1, 0, 0}, n, -2, kLine);
    EXPECT_FALSE(iv.empty());
    iv = clipToHalfSpace({0, 0, 1}, {1, 0, 0}, n, -2, kLine);
    expectFinite(iv);
    EXPECT_TRUE(iv.empty());
    // Lying exactly in the plane is kept (inclusive).
    iv = clipToHalfSpace({0, 0, 2}, {1, 0, 0}, n, -2, kLine);
    EXPECT_FALSE(iv.empty());
}
