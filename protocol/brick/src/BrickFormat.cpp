#include "lightbox/brick/BrickFormat.h"

#include <xxhash.h>

namespace lightbox::brick {

namespace {
std::uint64_t spreadBits(std::uint64_t v) {
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
}
}  // namespace

std::uint64_t mortonEncode(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
    return spreadBits(x) | spreadBits(y) << 1 | spreadBits(z) << 2;
}

OctreeLayout::OctreeLayout(const Index3& dims0, int brickSize) : brickSize_(brickSize) {
    if (brickSize != 16 && brickSize != 32 && brickSize != 64)
        throw StoreError("brick size must be 16, 32 or 64, not " + std::to_string(brickSize));
    for (auto d : dims0)
        if (d <= 0 || d > (std::int64_t{1} << 24))
            throw StoreError("volume dimension out of range: " + std::to_string(d));
    Index3 dims = dims0;
    for (int l = 0;; ++l) {
        LevelLayout lv;
        lv.level = l;
        lv.dims = dims;
        for (int a = 0; a < 3; ++a) lv.grid[a] = (dims[a] + brickSize - 1) / brickSize;
        levels_.push_back(lv);
        if (lv.grid[0] == 1 && lv.grid[1] == 1 && lv.grid[2] == 1) break;
        for (auto& d : dims) d = (d + 1) / 2;
    }
}

std::size_t OctreeLayout::voxelsPerBrick() const {
    const std::size_t n = static_cast<std::size_t>(brickSize_) + 2 * kApron;
    return n * n * n;
}

VolumeGeometry OctreeLayout::levelGeometry(const VolumeGeometry& g0, int l) const {
    VolumeGeometry g = g0;
    const double scale = static_cast<double>(std::int64_t{1} << l);
    g.dims = level(l).dims;
    for (int a = 0; a < 3; ++a) g.spacing[a] = g0.spacing[a] * scale;
    const double shift = (scale - 1.0) / 2.0;
    g.origin = g0.voxelToPatient({shift, shift, shift});
    return g;
}

std::uint64_t checksum64(const void* data, std::size_t size) { return XXH3_64bits(data, size); }

}  // namespace lightbox::brick
