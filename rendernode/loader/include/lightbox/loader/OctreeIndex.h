/// @brief The compact octree index of a working set that the GPU ray caster walks without a
/// stack: leaves point into the brick pool, every entry has neighbour pointers (ropes).
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/display/Vec3.h"
#include "lightbox/loader/WorkingSetSelector.h"
#include "shaders/OctreeIndexLayout.h"

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

namespace lightbox::loader {

/// One entry as the shader reads it (rendernode/shaders/OctreeIndexLayout.h): 4 ivec4 texels.
struct IndexEntry {
    /// Texel 0, everything a ray's walk reads of the entry: packedBrick is the brick
    /// coordinates, x | y << 10 | z << 20 (one texel fetch per entry visited).
    std::int32_t firstChild = -1, slot = -1, level = 0, packedBrick = 0;
    std::array<std::int32_t, 3> brick{0, 0, 0};
    std::int32_t node = -1;
    std::array<std::int32_t, 6> neighbours{-1, -1, -1, -1, -1, -1};  ///< -x +x -y +y -z +z
    std::int32_t flags = 0, unused = 0;
};
static_assert(sizeof(IndexEntry) == 16 * sizeof(std::int32_t));

/// The index of one working set. Coordinates are level-0 voxel coordinates: voxel centres at
/// integers, the volume box from -0.5 to dims - 0.5; a level-l voxel v covers level-0 voxels
/// [v 2^l, (v + 1) 2^l).
class OctreeIndex {
public:
    /// Entry 0 is the root. `slotFor` gives the pool slot a selection leaf samples (its own
    /// brick or its nearest resident ancestor's), or -1 when there is nothing to sample.
    static OctreeIndex build(const brick::BrickStoreReader& store, const WorkingSet& ws,
                             const std::function<int(const SelectionLeaf&)>& slotFor);

    const std::vector<IndexEntry>& entries() const { return entries_; }
    const std::array<int, 3>& dims() const { return dims_; }
    int brickSize() const { return brickSize_; }

    /// The entry's box in level-0 voxel coordinates (clipped to the volume box).
    void box(int entry, display::Vec3& lo, display::Vec3& hi) const;
    /// The leaf under `start` whose box holds p (p on a split plane goes to the upper child).
    int descend(int start, display::Vec3 p) const;
    int locate(display::Vec3 p) const { return descend(0, p); }

    /// The stackless walk the shader does, in double precision: the leaves the ray o + t d
    /// (voxel coordinates) crosses for t in [t0, t1], in order, each with the part [ta, tb] of
    /// the segment inside it. Enter by descent from the root, then leave each leaf through
    /// its nearest exit face and descend from that face's neighbour.
    void walk(display::Vec3 o, display::Vec3 d, double t0, double t1,
              const std::function<void(int entry, double ta, double tb)>& visit) const;

private:
    std::vector<IndexEntry> entries_;
    std::array<int, 3> dims_{0, 0, 0};
    int brickSize_ = 32;
};

}  // namespace lightbox::loader
