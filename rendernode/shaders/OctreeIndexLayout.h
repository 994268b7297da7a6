/// @brief The octree index texture's layout: one text read by C++ (loader) and GLSL (caster).
// An entry is 4 RGBA32I texels of an integer buffer texture:
//   0: firstChild entry (-1: leaf), pool slot (-1: nothing to sample), level, brick
//      coordinates at its level packed as x | y << 10 | z << 20 (all the walk reads)
//   1: brick coordinates at its level (xyz), store node (-1 for an outside filler)
//   2: neighbour entries across the -x, +x, -y, +y faces (-1: the volume ends there)
//   3: neighbour entries across the -z, +z faces, flags, 0
// Inner entries have all 8 children at firstChild + (dx | dy << 1 | dz << 2); children the
// store lacks (beyond the volume) are outside fillers that no clipped ray reaches.
// A neighbour is the entry of the same level across the face, or the leaf covering it where
// the index is coarser there; the walk descends from it, so it never restarts at the root.
#ifndef LIGHTBOX_SHADERS_OCTREE_INDEX_LAYOUT_H
#define LIGHTBOX_SHADERS_OCTREE_INDEX_LAYOUT_H

#ifdef __cplusplus
namespace lightbox::loader::index_layout {
#define LB_CONST(type, name, value) inline constexpr type name = value;
#else
#define LB_CONST(type, name, value) const type name = value;
#endif

LB_CONST(int, LB_INDEX_TEXELS_PER_ENTRY, 4)
LB_CONST(int, LB_INDEX_FLAG_LEAF, 1)
LB_CONST(int, LB_INDEX_FLAG_OUTSIDE, 2)
LB_CONST(int, LB_INDEX_NO_ENTRY, -1)
LB_CONST(int, LB_INDEX_BRICKS_PER_AXIS, 1024)  // 10 bits per packed brick coordinate

#ifdef __cplusplus
}  // namespace lightbox::loader::index_layout
#endif
#undef LB_CONST

#endif
