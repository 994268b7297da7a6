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

template <typename T>
void rangesOf(const std::byte* raw, const CellLayout& l, std::vector<float>& out) {
    const int side = l.brickSize + 2, C = l.cellsPerEdge;
    const auto at = [&](int x, int y, int z) {
        T v;
        std::memcpy(&v, raw + ((std::size_t(z) * side + y) * side + x) * sizeof(T), sizeof(T));
        return float(v);
    };
    // Separable: rows along x, then y, then z; each pass keeps (min, max) pairs.
    std::vector<float> rx(std::size_t(side) * side * C * 2), ry(std::size_t(side) * C * C * 2);
    for (int z = 0; z < side; ++z)
        for (int y = 0; y < side; ++y)
            for (int c = 0; c < C; ++c) {
                float lo = at(firstSample(l, c), y, z), hi = lo;
                for (int x = firstSample(l, c) + 1; x <= lastSample(l, c); ++x) {
                    const float v = at(x, y, z);
                    lo = std::min(lo, v);
                    hi = std::max(hi, v);
                }
                float* d = &rx[((std::size_t(z) * side + y) * C + c) * 2];
                d[0] = lo;
                d[1] = hi;
            }
    for (int z = 0; z < side; ++z)
        for (int cy = 0; cy < C; ++cy)
            for (int cx = 0; cx < C; ++cx) {
                float lo = rx[((std::size_t(z) * side + firstSample(l, cy)) * C + cx) * 2];
                float hi = lo;
                for (int y = firstSample(l, cy); y <= lastSample(l, cy); ++y) {
                    const float* s = &rx[((std::size_t(z) * side + y) * C + cx) * 2];
                    lo = std::min(lo, s[0]);
                    hi = std::max(hi, s[1]);
                }
                float* d = &ry[((std::size_t(z) * C + cy) * C + cx) * 2];
                d[0] = lo;
                d[1] = hi;
            }
    for (int cz = 0; cz < C; ++cz)
        for (int cy = 0; cy < C; ++cy)
            for (int cx = 0; cx < C; ++cx) {
                float lo = ry[((std::size_t(firstSample(l, cz)) * C + cy) * C + cx) * 2];
                float hi = lo;
                for (int z = firstSample(l, cz); z <= lastSample(l, cz); ++z) {
                    const float* s = &ry[((std::size_t(z) * C + cy) * C + cx) * 2];
                    lo = std::min(lo, s[0]);
                    hi = std::max(hi, s[1]);
                }
                float* d = &out[((std::size_t(cz) * C + cy) * C + cx) * 2];
                d[0] = lo;
                d[1] = hi;
            }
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

CellBox visibleCellBox(std::span<const float> ranges, const CellLayout& l,
                       const VisibleRange& visible) {
    const int C = l.cellsPerEdge;
    if (C < 1 || ranges.size() != std::size_t(l.cellCount()) * 2)
        throw std::invalid_argument("visible cell box: " + std::to_string(ranges.size()) +
                                    " range values for " + std::to_string(l.cellCount()) +
                                    " cells");
    CellBox box;
    box.lo = {C, C, C};
    box.hi = {-1, -1, -1};
    for (int z = 0; z < C; ++z)
        for (int y = 0; y < C; ++y)
            for (int x = 0; x < C; ++x) {
                const std::size_t i = (std::size_t(z) * C + std::size_t(y)) * std::size_t(C) +
                                      std::size_t(x);
                if (!visible.cellVisible(ranges[2 * i], ranges[2 * i + 1])) continue;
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

}  // namespace lightbox::loader
