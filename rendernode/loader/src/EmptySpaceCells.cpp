/// @brief Cell value ranges (separable min/max) and the box of visible cells.
#include "lightbox/loader/EmptySpaceCells.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <stdexcept>
#include <string>

namespace lightbox::loader {

CellLayout cellLayout(int brickSize) {
    if (brickSize < 1)
        throw std::invalid_argument("cell layout: brick size " + std::to_string(brickSize));
    CellLayout l;
    l.brickSize = brickSize;
    l.cellEdge = (brickSize + 7) / 8;
    l.cellsPerEdge = (brickSize + l.cellEdge - 1) / l.cellEdge;
    return l;
}

namespace {

// Cell c reads samples [c E, min(c E + E, B) + 1] along an axis (voxel v is sample v + 1).
int firstSample(const CellLayout& l, int c) { return c * l.cellEdge; }
int lastSample(const CellLayout& l, int c) {
    return std::min(c * l.cellEdge + l.cellEdge, l.brickSize) + 1;
}

// Merges the (min, max) pairs of `in` (extents n, x fastest) along `axis`: the samples of each
// cell's footprint become one pair of `out`, whose extent on that axis is cellsPerEdge.
void reduceAlong(const std::vector<float>& in, std::array<int, 3> n, int axis,
                 const CellLayout& l, std::vector<float>& out) {
    std::array<int, 3> m = n;
    const auto a = std::size_t(axis);
    m[a] = l.cellsPerEdge;
    const std::array<std::size_t, 3> stride{2, 2 * std::size_t(n[0]),
                                            2 * std::size_t(n[0]) * std::size_t(n[1])};
    float* d = out.data();
    for (int z = 0; z < m[2]; ++z)
        for (int y = 0; y < m[1]; ++y)
            for (int x = 0; x < m[0]; ++x, d += 2) {
                std::array<int, 3> p{x, y, z};
                const int c = p[a];
                p[a] = firstSample(l, c);
                const float* s = &in[std::size_t(p[0]) * stride[0] + std::size_t(p[1]) * stride[1] +
                                     std::size_t(p[2]) * stride[2]];
                float lo = s[0], hi = s[1];
                for (int v = p[a] + 1; v <= lastSample(l, c); ++v) {
                    s += stride[a];
                    lo = std::min(lo, s[0]);
                    hi = std::max(hi, s[1]);
                }
                d[0] = lo;
                d[1] = hi;
            }
}

// The OR of the masks of `in` (extents n, x fastest) over each cell's footprint along `axis`,
// as reduceAlong merges ranges.
void orAlong(const std::vector<std::uint64_t>& in, std::array<std::size_t, 3> n, int axis,
             const CellLayout& l, std::vector<std::uint64_t>& out) {
    std::array<std::size_t, 3> m = n;
    const auto a = std::size_t(axis);
    m[a] = std::size_t(l.cellsPerEdge);
    const std::array<std::size_t, 3> stride{1, n[0], n[0] * n[1]};
    std::uint64_t* d = out.data();
    for (std::size_t z = 0; z < m[2]; ++z)
        for (std::size_t y = 0; y < m[1]; ++y)
            for (std::size_t x = 0; x < m[0]; ++x, ++d) {
                std::array<std::size_t, 3> p{x, y, z};
                const int c = int(p[a]);
                std::uint64_t bits = 0;
                for (int v = firstSample(l, c); v <= lastSample(l, c); ++v) {
                    p[a] = std::size_t(v);
                    bits |= in[p[0] * stride[0] + p[1] * stride[1] + p[2] * stride[2]];
                }
                *d = bits;
            }
}

template <typename T>
void rangesOf(const std::byte* raw, const CellLayout& l, std::vector<float>& out) {
    const int side = l.brickSize + 2, C = l.cellsPerEdge;
    // Separable: rows along x from the samples, then pairs merged along y and along z.
    std::vector<float> rx(std::size_t(side) * side * C * 2), ry(std::size_t(side) * C * C * 2);
    std::vector<T> row(static_cast<std::size_t>(side));
    float* d = rx.data();
    for (int z = 0; z < side; ++z)
        for (int y = 0; y < side; ++y) {
            std::memcpy(row.data(), raw + (std::size_t(z) * side + y) * side * sizeof(T),
                        std::size_t(side) * sizeof(T));
            for (int c = 0; c < C; ++c, d += 2) {
                float lo = float(row[std::size_t(firstSample(l, c))]), hi = lo;
                for (int x = firstSample(l, c) + 1; x <= lastSample(l, c); ++x) {
                    lo = std::min(lo, float(row[std::size_t(x)]));
                    hi = std::max(hi, float(row[std::size_t(x)]));
                }
                d[0] = lo;
                d[1] = hi;
            }
        }
    reduceAlong(rx, {C, side, side}, 1, l, ry);
    reduceAlong(ry, {C, C, side}, 2, l, out);
}

}  // namespace

std::vector<float> cellValueRanges(std::span<const std::byte> samples, brick::ScalarType type,
                                   const CellLayout& l) {
    const std::size_t side = std::size_t(l.brickSize) + 2;
    const std::size_t want = side * side * side * brick::bytesPerVoxel(type);
    if (l.cellsPerEdge < 1 || samples.size() != want)
        throw std::invalid_argument("cell ranges: " + std::to_string(samples.size()) +
                                    " bytes of scalar samples, expected " + std::to_string(want));
    std::vector<float> out(std::size_t(l.cellCount()) * 2);
    switch (type) {
    case brick::ScalarType::UInt8: rangesOf<std::uint8_t>(samples.data(), l, out); break;
    case brick::ScalarType::UInt16: rangesOf<std::uint16_t>(samples.data(), l, out); break;
    case brick::ScalarType::Int16: rangesOf<std::int16_t>(samples.data(), l, out); break;
    case brick::ScalarType::Float32: rangesOf<float>(samples.data(), l, out); break;
    }
    return out;
}

bool VisibleRange::cellVisible(float storedMin, float storedMax) const {
    const double a = storedMin * slope + intercept, b = storedMax * slope + intercept;
    return !(std::max(a, b) < lo || std::min(a, b) > hi);
}

namespace {

// The smallest box holding every cell i (x fastest) with visible(i), among the cells from
// `first` to `last` on each axis.
template <typename Visible>
CellBox boxOfCells(const CellLayout& l, std::array<int, 3> first, std::array<int, 3> last,
                   Visible visible) {
    const int C = l.cellsPerEdge;
    CellBox box;
    box.lo = {C, C, C};
    box.hi = {-1, -1, -1};
    for (int z = first[2]; z <= last[2]; ++z)
        for (int y = first[1]; y <= last[1]; ++y)
            for (int x = first[0]; x <= last[0]; ++x) {
                if (!visible((std::size_t(z) * C + std::size_t(y)) * std::size_t(C) +
                             std::size_t(x)))
                    continue;
                const int c[3] = {x, y, z};
                for (std::size_t a = 0; a < 3; ++a) {
                    box.lo[a] = std::min(box.lo[a], c[a]);
                    box.hi[a] = std::max(box.hi[a], c[a]);
                }
                box.empty = false;
            }
    if (box.empty) box.lo = box.hi = {0, 0, 0};
    return box;
}

template <typename Visible>
OctantCellBoxes octantBoxesOfCells(const CellLayout& l, Visible visible) {
    OctantCellBoxes boxes;
    for (int o = 0; o < kCellOctants; ++o) {
        std::array<int, 3> first{}, last{};
        for (std::size_t a = 0; a < 3; ++a) {
            const auto span = octantCellSpan(l, (o >> a & 1) != 0);
            first[a] = span[0];
            last[a] = span[1];
        }
        boxes[std::size_t(o)] = boxOfCells(l, first, last, visible);
    }
    return boxes;
}

}  // namespace

std::array<int, 2> octantCellSpan(const CellLayout& l, bool upper) {
    const int half = (l.cellsPerEdge + 1) / 2;
    return upper ? std::array<int, 2>{half, l.cellsPerEdge - 1} : std::array<int, 2>{0, half - 1};
}

OctantCellBoxes octantCellBoxes(const CellBox& box, const CellLayout& l) {
    OctantCellBoxes boxes;
    for (int o = 0; o < kCellOctants; ++o) {
        CellBox& b = boxes[std::size_t(o)];
        b.empty = box.empty;
        for (std::size_t a = 0; a < 3 && !b.empty; ++a) {
            const auto span = octantCellSpan(l, (o >> a & 1) != 0);
            b.lo[a] = std::max(box.lo[a], span[0]);
            b.hi[a] = std::min(box.hi[a], span[1]);
            b.empty = b.lo[a] > b.hi[a];
        }
        if (b.empty) b.lo = b.hi = {0, 0, 0};
    }
    return boxes;
}

namespace {

// Visible(i) for cell i from its value range; throws std::invalid_argument when `ranges` does
// not fit the layout.
auto rangeVisibility(std::span<const float> ranges, const CellLayout& l,
                     const VisibleRange& visible, const char* what) {
    if (l.cellsPerEdge < 1 || ranges.size() != std::size_t(l.cellCount()) * 2)
        throw std::invalid_argument(std::string(what) + ": " + std::to_string(ranges.size()) +
                                    " range values for " + std::to_string(l.cellCount()) +
                                    " cells");
    return [ranges, visible](std::size_t i) {
        return visible.cellVisible(ranges[2 * i], ranges[2 * i + 1]);
    };
}

// The same from label masks.
auto labelVisibility(std::span<const std::uint64_t> masks, const CellLayout& l,
                     std::uint64_t visibleBits, const char* what) {
    if (l.cellsPerEdge < 1 || masks.size() != std::size_t(l.cellCount()))
        throw std::invalid_argument(std::string(what) + ": " + std::to_string(masks.size()) +
                                    " masks for " + std::to_string(l.cellCount()) + " cells");
    return [masks, visibleBits](std::size_t i) { return (masks[i] & visibleBits) != 0; };
}

}  // namespace

OctantCellBoxes visibleOctantCellBoxes(std::span<const float> ranges, const CellLayout& l,
                                       const VisibleRange& visible) {
    return octantBoxesOfCells(l, rangeVisibility(ranges, l, visible, "visible cell boxes"));
}

OctantCellBoxes visibleOctantLabelCellBoxes(std::span<const std::uint64_t> masks,
                                            const CellLayout& l, std::uint64_t visibleBits) {
    return octantBoxesOfCells(l,
                              labelVisibility(masks, l, visibleBits, "visible label cell boxes"));
}

std::vector<std::uint64_t> cellLabelMasks(std::span<const std::byte> labels,
                                          const CellLayout& l) {
    const std::size_t side = std::size_t(l.brickSize) + 2;
    if (l.cellsPerEdge < 1 || labels.size() != side * side * side * 2)
        throw std::invalid_argument("cell label masks: " + std::to_string(labels.size()) +
                                    " bytes of label samples, expected " +
                                    std::to_string(side * side * side * 2));
    const std::size_t C = std::size_t(l.cellsPerEdge);
    // Separable OR over the ranges' footprint (the cell's voxels and one more on each side):
    // rows along x, then merged along y and along z.
    const auto first = [&](std::size_t c) { return std::size_t(firstSample(l, int(c))); };
    const auto last = [&](std::size_t c) { return std::size_t(lastSample(l, int(c))); };
    std::vector<std::uint64_t> rx(side * side * C), ry(side * C * C), out(C * C * C);
    for (std::size_t z = 0; z < side; ++z)
        for (std::size_t y = 0; y < side; ++y) {
            const std::byte* row = labels.data() + (z * side + y) * side * 2;
            for (std::size_t c = 0; c < C; ++c) {
                std::uint64_t bits = 0;
                for (std::size_t x = first(c); x <= last(c); ++x) {
                    std::uint16_t id;
                    std::memcpy(&id, row + 2 * x, 2);
                    if (id != 0) bits |= labelBit(id);
                }
                rx[(z * side + y) * C + c] = bits;
            }
        }
    orAlong(rx, {C, side, side}, 1, l, ry);
    orAlong(ry, {C, C, side}, 2, l, out);
    return out;
}

}  // namespace lightbox::loader
