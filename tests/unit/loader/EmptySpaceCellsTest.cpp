/// @brief Empty-space cells: every trilinear read of a sample lies in its cell's range, the
/// visible box holds exactly the cells a brute-force scan finds visible, and label masks hold
/// every label of each cell's footprint.
#include "lightbox/loader/EmptySpaceCells.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

using namespace lightbox;
using namespace lightbox::loader;

namespace {

// (B+2)^3 int16 samples, x fastest, from f(x, y, z) on sample coordinates.
template <typename F>
std::vector<std::byte> brickSamples(int B, F f) {
    const int side = B + 2;
    std::vector<std::byte> raw(std::size_t(side) * side * side * 2);
    for (int z = 0; z < side; ++z)
        for (int y = 0; y < side; ++y)
            for (int x = 0; x < side; ++x) {
                const std::int16_t v = f(x, y, z);
                std::memcpy(raw.data() + ((std::size_t(z) * side + y) * side + x) * 2, &v, 2);
            }
    return raw;
}

// The box holding every octant's box: the box of all the brick's visible cells.
CellBox hullOf(const OctantCellBoxes& boxes) {
    CellBox hull;
    for (const CellBox& b : boxes) {
        if (b.empty) continue;
        for (std::size_t a = 0; a < 3; ++a) {
            hull.lo[a] = hull.empty ? b.lo[a] : std::min(hull.lo[a], b.lo[a]);
            hull.hi[a] = hull.empty ? b.hi[a] : std::max(hull.hi[a], b.hi[a]);
        }
        hull.empty = false;
    }
    return hull;
}
CellBox visibleBox(std::span<const float> ranges, const CellLayout& l, const VisibleRange& v) {
    return hullOf(visibleOctantCellBoxes(ranges, l, v));
}
CellBox labelBox(std::span<const std::uint64_t> masks, const CellLayout& l, std::uint64_t bits) {
    return hullOf(visibleOctantLabelCellBoxes(masks, l, bits));
}

double sampleAt(const std::vector<std::byte>& raw, int B, int x, int y, int z) {
    const int side = B + 2;
    std::int16_t v;
    std::memcpy(&v, raw.data() + ((std::size_t(z) * side + y) * side + x) * 2, 2);
    return v;
}

// Trilinear at brick voxel coordinate u (voxel v is sample v + 1), as a GPU filter reads it.
double trilinear(const std::vector<std::byte>& raw, int B, const double u[3]) {
    int i[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        const double s = u[a] + 1;
        i[a] = int(std::floor(s));
        f[a] = s - i[a];
    }
    double out = 0;
    for (int c = 0; c < 8; ++c) {
        double w = 1;
        int p[3];
        for (int a = 0; a < 3; ++a) {
            const int bit = c >> a & 1;
            p[a] = i[a] + bit;
            w *= bit ? f[a] : 1 - f[a];
        }
        out += w * sampleAt(raw, B, p[0], p[1], p[2]);
    }
    return out;
}

}  // namespace

TEST(EmptySpaceCells, LayoutHasAtMostEightCellsPerEdgeCoveringTheBrick) {
    for (int B : {1, 5, 8, 16, 20, 32, 33, 64, 100}) {
        const CellLayout l = cellLayout(B);
        EXPECT_LE(l.cellsPerEdge, 8) << B;
        EXPECT_GE(l.cellsPerEdge * l.cellEdge, B) << B;
        EXPECT_LT((l.cellsPerEdge - 1) * l.cellEdge, B) << B;
    }
    EXPECT_EQ(cellLayout(32).cellEdge, 4);
    EXPECT_THROW(cellLayout(0), std::invalid_argument);
}

TEST(EmptySpaceCells, EveryTrilinearReadOfASampleLiesInItsCellsRange) {
    std::mt19937 rng(7);
    // Sparse spikes in air: a footprint one voxel short shows as a read above its range.
    std::uniform_int_distribution<int> value(-1000, 3000), spike(0, 60);
    for (int B : {20, 32}) {
        const auto raw = brickSamples(B, [&](int, int, int) {
            return std::int16_t(spike(rng) == 0 ? value(rng) : -1000);
        });
        const CellLayout l = cellLayout(B);
        const auto ranges = cellValueRanges(raw, brick::ScalarType::Int16, l);
        ASSERT_EQ(ranges.size(), std::size_t(l.cellCount()) * 2);
        // Samples of a ray lie in their leaf: brick voxel coordinates in [-0.5, B - 0.5].
        std::uniform_real_distribution<double> pos(-0.5, B - 0.5 - 1e-9);
        for (int n = 0; n < 20000; ++n) {
            const double u[3] = {pos(rng), pos(rng), pos(rng)};
            int c[3];
            for (int a = 0; a < 3; ++a)
                c[a] = std::min(l.cellsPerEdge - 1, int(std::floor((u[a] + 0.5) / l.cellEdge)));
            const std::size_t i =
                (std::size_t(c[2]) * l.cellsPerEdge + c[1]) * l.cellsPerEdge + c[0];
            const double v = trilinear(raw, B, u);
            ASSERT_GE(v, ranges[2 * i] - 1e-9) << B << " cell " << i;
            ASSERT_LE(v, ranges[2 * i + 1] + 1e-9) << B << " cell " << i;
        }
    }
}

TEST(EmptySpaceCells, RangesAreTheMinimumAndMaximumOfEachCellsFootprint) {
    const int B = 20;  // cells of 3 voxels, the last one 2
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> value(-500, 500);
    const auto raw = brickSamples(B, [&](int, int, int) { return std::int16_t(value(rng)); });
    const CellLayout l = cellLayout(B);
    const auto ranges = cellValueRanges(raw, brick::ScalarType::Int16, l);
    const int C = l.cellsPerEdge, E = l.cellEdge;
    for (int cz = 0; cz < C; ++cz)
        for (int cy = 0; cy < C; ++cy)
            for (int cx = 0; cx < C; ++cx) {
                double lo = 1e9, hi = -1e9;
                // Voxels cE - 1 .. min(cE + E, B), i.e. samples cE .. min(cE + E, B) + 1.
                for (int z = cz * E; z <= std::min(cz * E + E, B) + 1; ++z)
                    for (int y = cy * E; y <= std::min(cy * E + E, B) + 1; ++y)
                        for (int x = cx * E; x <= std::min(cx * E + E, B) + 1; ++x) {
                            lo = std::min(lo, sampleAt(raw, B, x, y, z));
                            hi = std::max(hi, sampleAt(raw, B, x, y, z));
                        }
                const std::size_t i = (std::size_t(cz) * C + cy) * C + cx;
                EXPECT_EQ(ranges[2 * i], lo);
                EXPECT_EQ(ranges[2 * i + 1], hi);
            }
    EXPECT_THROW(cellValueRanges(std::span(raw).first(raw.size() - 2), brick::ScalarType::Int16, l),
                 std::invalid_argument);
}

TEST(EmptySpaceCells, OctantBoxesTogetherBoundExactlyTheVisibleCells) {
    const int B = 32;
    // A ball of soft tissue (40 HU) in air (-1000 HU) around voxel (20, 9, 14), radius 4.
    const auto raw = brickSamples(B, [](int x, int y, int z) {
        const double d = std::hypot(x - 1 - 20.0, y - 1 - 9.0, z - 1 - 14.0);
        return std::int16_t(d <= 4 ? 40 : -1000);
    });
    const CellLayout l = cellLayout(B);
    const auto ranges = cellValueRanges(raw, brick::ScalarType::Int16, l);
    const VisibleRange tissue{-200, 3000, 1, 0};
    const CellBox box = visibleBox(ranges, l, tissue);
    ASSERT_FALSE(box.empty);
    // Voxels 16..24, 5..13, 10..18 plus one on each side, in cells of 4 (voxel v in cell
    // floor((v + 1) / 4) at the low side, floor(v / 4) at the high side).
    EXPECT_EQ(box.lo, (std::array<int, 3>{3, 1, 2}));
    EXPECT_EQ(box.hi, (std::array<int, 3>{6, 3, 4}));
    // A rescale flips which side is visible: stored * -1 + 0 puts the ball at -40 HU.
    const VisibleRange flipped{-200, 3000, -1, 0};
    const CellBox all = visibleBox(ranges, l, flipped);
    EXPECT_EQ(all.lo, (std::array<int, 3>{0, 0, 0}));
    EXPECT_EQ(all.hi, (std::array<int, 3>{7, 7, 7}));
    EXPECT_TRUE(visibleBox(ranges, l, VisibleRange{5000, 6000, 1, 0}).empty);
    // Iso: [value, inf).
    EXPECT_FALSE(visibleBox(ranges, l, VisibleRange{0, INFINITY, 1, 0}).empty);
    EXPECT_TRUE(visibleBox(ranges, l, VisibleRange{41, INFINITY, 1, 0}).empty);
}

TEST(EmptySpaceCells, LabelMasksHoldEveryLabelOfEachCellsFootprint) {
    const int B = 20;  // cells of 3 voxels, the last one 2
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> id(0, 199), sparse(0, 19);
    // Mostly background; ids up to 199, so that ids 64 apart share a bit.
    const auto raw = brickSamples(
        B, [&](int, int, int) { return std::int16_t(sparse(rng) == 0 ? id(rng) : 0); });
    const CellLayout l = cellLayout(B);
    const auto masks = cellLabelMasks(raw, l);
    const int C = l.cellsPerEdge, E = l.cellEdge;
    ASSERT_EQ(masks.size(), std::size_t(C * C * C));
    for (int cz = 0; cz < C; ++cz)
        for (int cy = 0; cy < C; ++cy)
            for (int cx = 0; cx < C; ++cx) {
                std::uint64_t want = 0;
                for (int z = cz * E; z <= std::min(cz * E + E, B) + 1; ++z)
                    for (int y = cy * E; y <= std::min(cy * E + E, B) + 1; ++y)
                        for (int x = cx * E; x <= std::min(cx * E + E, B) + 1; ++x) {
                            const auto v = std::uint32_t(sampleAt(raw, B, x, y, z));
                            if (v != 0) want |= std::uint64_t(1) << (v % 64);
                        }
                const std::size_t i = (std::size_t(cz) * C + cy) * C + cx;
                EXPECT_EQ(masks[i], want) << "cell " << i;
            }
    EXPECT_THROW(cellLabelMasks(std::span(raw).first(raw.size() - 2), l), std::invalid_argument);
}

TEST(EmptySpaceCells, OctantLabelBoxesTogetherBoundTheCellsWithAVisibleLabel) {
    const int B = 32;
    // Label 3 in a block of voxels 8..11 x 20..23 x 0..5, label 70 (bit 6) at voxel (30, 30, 30).
    const auto raw = brickSamples(B, [](int x, int y, int z) {
        const int vx = x - 1, vy = y - 1, vz = z - 1;
        if (vx >= 8 && vx <= 11 && vy >= 20 && vy <= 23 && vz >= 0 && vz <= 5)
            return std::int16_t(3);
        return std::int16_t(vx == 30 && vy == 30 && vz == 30 ? 70 : 0);
    });
    const CellLayout l = cellLayout(B);
    const auto masks = cellLabelMasks(raw, l);
    // Label 3 alone: voxels 7..12, 19..24, -1..6 with the footprint's margin, cells of 4.
    const CellBox three = labelBox(masks, l, labelBit(3));
    ASSERT_FALSE(three.empty);
    EXPECT_EQ(three.lo, (std::array<int, 3>{1, 4, 0}));
    EXPECT_EQ(three.hi, (std::array<int, 3>{3, 6, 1}));
    // Label 70 alone: voxel 30 +- 1 lies in cell 7 on every axis.
    const CellBox seventy = labelBox(masks, l, labelBit(70));
    EXPECT_EQ(seventy.lo, (std::array<int, 3>{7, 7, 7}));
    EXPECT_EQ(seventy.hi, (std::array<int, 3>{7, 7, 7}));
    // Label 6 shares 70's bit: the box may only grow, never miss a visible cell.
    EXPECT_EQ(labelBox(masks, l, labelBit(6)).lo, seventy.lo);
    EXPECT_TRUE(labelBox(masks, l, labelBit(4)).empty);
    const CellBox both = labelBox(masks, l, labelBit(3) | labelBit(70));
    EXPECT_EQ(both.lo, three.lo);
    EXPECT_EQ(both.hi, seventy.hi);
}

TEST(EmptySpaceCells, OctantBoxesBoundExactlyTheVisibleCellsOfEachOctant) {
    // Scattered tissue in air, at B = 32 (8 cells per edge) and B = 20 (7: octant halves of 4
    // and 3 cells); a brute-force scan of every cell is the expectation.
    for (const int B : {32, 20}) {
        SCOPED_TRACE("B = " + std::to_string(B));
        std::mt19937 rng(B);
        std::uniform_int_distribution<int> pick(0, 399);
        const auto raw = brickSamples(
            B, [&](int, int, int) { return std::int16_t(pick(rng) == 0 ? 60 : -1000); });
        const CellLayout l = cellLayout(B);
        const auto ranges = cellValueRanges(raw, brick::ScalarType::Int16, l);
        const VisibleRange tissue{-200, 3000, 1, 0};
        const int C = l.cellsPerEdge, half = (C + 1) / 2;
        const OctantCellBoxes boxes = visibleOctantCellBoxes(ranges, l, tissue);
        int visibleCells = 0;
        for (int o = 0; o < kCellOctants; ++o) {
            std::array<int, 3> lo{C, C, C}, hi{-1, -1, -1};
            bool any = false;
            for (int z = 0; z < C; ++z)
                for (int y = 0; y < C; ++y)
                    for (int x = 0; x < C; ++x) {
                        const int c[3] = {x, y, z};
                        bool inOctant = true;
                        for (int a = 0; a < 3; ++a) inOctant = inOctant && ((c[a] >= half) == ((o >> a & 1) != 0));
                        const std::size_t i = (std::size_t(z) * C + y) * C + x;
                        if (!inOctant || !tissue.cellVisible(ranges[2 * i], ranges[2 * i + 1]))
                            continue;
                        any = true;
                        ++visibleCells;
                        for (std::size_t a = 0; a < 3; ++a) {
                            lo[a] = std::min(lo[a], c[a]);
                            hi[a] = std::max(hi[a], c[a]);
                        }
                    }
            const CellBox& b = boxes[std::size_t(o)];
            ASSERT_EQ(b.empty, !any) << "octant " << o;
            if (!any) continue;
            EXPECT_EQ(b.lo, lo) << "octant " << o;
            EXPECT_EQ(b.hi, hi) << "octant " << o;
        }
        // Sparse enough that some octant boxes are smaller than the brick's single box.
        ASSERT_GT(visibleCells, 8);
        const CellBox whole = visibleBox(ranges, l, tissue);
        int smaller = 0;
        for (const CellBox& b : boxes)
            smaller += !b.empty && (b.lo != whole.lo || b.hi != whole.hi) ? 1 : 0;
        EXPECT_GT(smaller, 0);
        // The single box cut to the octants holds each octant's box.
        const OctantCellBoxes cut = octantCellBoxes(whole, l);
        for (int o = 0; o < kCellOctants; ++o) {
            const CellBox& b = boxes[std::size_t(o)];
            if (b.empty) continue;
            ASSERT_FALSE(cut[std::size_t(o)].empty);
            for (std::size_t a = 0; a < 3; ++a) {
                EXPECT_LE(cut[std::size_t(o)].lo[a], b.lo[a]);
                EXPECT_GE(cut[std::size_t(o)].hi[a], b.hi[a]);
            }
        }
    }
    EXPECT_THROW(visibleOctantCellBoxes(std::vector<float>(10), cellLayout(32), VisibleRange{}),
                 std::invalid_argument);
}

TEST(EmptySpaceCells, OctantHalvesSplitEveryCellLayout) {
    // B = 32: 8 cells, halves 0-3 and 4-7; B = 20: 7 cells, 0-3 and 4-6; B = 1: one cell, whose
    // upper half is empty.
    EXPECT_EQ(octantCellSpan(cellLayout(32), false), (std::array<int, 2>{0, 3}));
    EXPECT_EQ(octantCellSpan(cellLayout(32), true), (std::array<int, 2>{4, 7}));
    EXPECT_EQ(octantCellSpan(cellLayout(20), true), (std::array<int, 2>{4, 6}));
    EXPECT_EQ(octantCellSpan(cellLayout(1), false), (std::array<int, 2>{0, 0}));
    const auto upper = octantCellSpan(cellLayout(1), true);
    EXPECT_LT(upper[1], upper[0]);
    CellBox all;
    all.empty = false;
    const OctantCellBoxes one = octantCellBoxes(all, cellLayout(1));
    EXPECT_FALSE(one[0].empty);
    for (int o = 1; o < kCellOctants; ++o) EXPECT_TRUE(one[std::size_t(o)].empty) << o;
}

TEST(EmptySpaceCells, OctantLabelBoxesSplitALabelAcrossTheOctantPlanes) {
    const int B = 32;
    // Label 3 in voxels 12..19 on x (cells 3..4 with the margin: both x halves), 0..3 on y and z.
    const auto raw = brickSamples(B, [](int x, int y, int z) {
        const int vx = x - 1, vy = y - 1, vz = z - 1;
        return std::int16_t(vx >= 13 && vx <= 18 && vy >= 0 && vy <= 3 && vz >= 0 && vz <= 3 ? 3 : 0);
    });
    const CellLayout l = cellLayout(B);
    const auto masks = cellLabelMasks(raw, l);
    const OctantCellBoxes boxes = visibleOctantLabelCellBoxes(masks, l, labelBit(3));
    // Voxels 12..19 with the margin: cells 3 and 4 on x, cells 0..1 on y and z.
    ASSERT_FALSE(boxes[0].empty);
    ASSERT_FALSE(boxes[1].empty);
    EXPECT_EQ(boxes[0].lo, (std::array<int, 3>{3, 0, 0}));
    EXPECT_EQ(boxes[0].hi, (std::array<int, 3>{3, 1, 1}));
    EXPECT_EQ(boxes[1].lo, (std::array<int, 3>{4, 0, 0}));
    EXPECT_EQ(boxes[1].hi, (std::array<int, 3>{4, 1, 1}));
    for (int o = 2; o < kCellOctants; ++o) EXPECT_TRUE(boxes[std::size_t(o)].empty) << o;
    EXPECT_THROW(visibleOctantLabelCellBoxes(std::span(masks).first(3), l, labelBit(3)),
                 std::invalid_argument);
}
