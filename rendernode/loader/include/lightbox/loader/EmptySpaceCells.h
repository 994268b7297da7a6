/// @brief Empty-space skipping inside a brick: value ranges of small cells and, for what the
/// transfer function (or iso value) makes visible, the box of cells a ray must sample. Plain
/// C++: the GPU caster clips each leaf's samples to that box.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace lightbox::loader {

/// A brick of B voxels per edge splits into cellsPerEdge^3 cells of cellEdge voxels (the last
/// ones may be shorter); at most 8 per edge, so a box packs into 4 bits per bound.
struct CellLayout {
    int brickSize = 0, cellEdge = 1, cellsPerEdge = 0;
    int cellCount() const { return cellsPerEdge * cellsPerEdge * cellsPerEdge; }
};
/// cellEdge = ceil(B / 8); throws std::invalid_argument for B < 1.
CellLayout cellLayout(int brickSize);

/// Per cell (x fastest): the smallest and largest stored scalar that trilinear interpolation
/// can read for a sample whose nearest voxel lies in the cell: the cell's voxels and one more
/// on every side, apron included. `samples` is one decoded scalar channel, (B+2)^3 samples of
/// `type`, x fastest. Returns 2 * cellCount floats (min, max). Throws std::invalid_argument
/// when the size does not match.
std::vector<float> cellValueRanges(std::span<const std::byte> samples, brick::ScalarType type,
                                   const CellLayout& layout);

/// Real values in [lo, hi] may be visible (the transfer function's opaque range, or [iso, inf)
/// for first-hit surfaces); real = stored * slope + intercept.
struct VisibleRange {
    double lo = 0, hi = -1, slope = 1, intercept = 0;
    /// The working-set selector's leaf test, on a cell's stored range.
    bool cellVisible(float storedMin, float storedMax) const;
    bool operator==(const VisibleRange&) const = default;
};

/// A box of cells, lo..hi inclusive per axis; `empty` when it holds none.
struct CellBox {
    bool empty = true;
    std::array<int, 3> lo{}, hi{};
};

/// A brick's cells split into octants (cells below and from ceil(C / 2) on each axis), octant
/// o = x | y << 1 | z << 2 for the upper half on each set bit. One box per octant hugs what a
/// single box cannot: tissue in one corner and air in the opposite one.
inline constexpr int kCellOctants = 8;
using OctantCellBoxes = std::array<CellBox, kCellOctants>;
/// The first and last cell of octant half `upper` on an axis (last < first: that half is empty).
std::array<int, 2> octantCellSpan(const CellLayout& layout, bool upper);
/// Per octant, the smallest box of its cells that may be visible: a ray needs no sample of the
/// brick outside them. Throws std::invalid_argument when `ranges` does not fit the layout.
OctantCellBoxes visibleOctantCellBoxes(std::span<const float> ranges, const CellLayout& layout,
                                       const VisibleRange& visible);
/// `box` cut to each octant (what a ray needs of the brick when only the box is known).
OctantCellBoxes octantCellBoxes(const CellBox& box, const CellLayout& layout);

/// Labels: bit (id % 64) of a label id.
inline std::uint64_t labelBit(std::uint32_t id) { return std::uint64_t(1) << (id % 64); }
/// Per cell (x fastest): the labelBit of every nonzero label id among the cell's voxels and
/// one more on every side (so that a sample rounding puts just outside its cell is still
/// covered), apron included. `labels` is one decoded label channel, (B+2)^3 uint16 samples. Throws
/// std::invalid_argument when the size does not match.
std::vector<std::uint64_t> cellLabelMasks(std::span<const std::byte> labels,
                                          const CellLayout& layout);
/// Per octant, the smallest box of its cells with a label of `visibleBits` (the labelBit of each
/// visible id: ids 64 apart share a bit, which only keeps more cells).
OctantCellBoxes visibleOctantLabelCellBoxes(std::span<const std::uint64_t> masks,
                                            const CellLayout& layout, std::uint64_t visibleBits);

}  // namespace lightbox::loader
