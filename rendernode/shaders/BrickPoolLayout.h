/// @brief The brick pool's GPU layout: one text read by C++ and GLSL, std430 checked in C++.
// GLSL includes this file through gl::ShaderLibrary; C++ through "shaders/BrickPoolLayout.h".
// Only the common subset of both languages appears outside the __cplusplus blocks.
#ifndef LIGHTBOX_SHADERS_BRICK_POOL_LAYOUT_H
#define LIGHTBOX_SHADERS_BRICK_POOL_LAYOUT_H

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>
namespace lightbox::gl::layout {
// std430 aligns every vec4 to 16 bytes; these mirror that so the structs below match bit for bit.
struct alignas(16) ivec4 {
    std::int32_t x, y, z, w;
};
struct alignas(16) vec4 {
    float x, y, z, w;
};
#define LB_CONST(type, name, value) inline constexpr type name = value;
#else
#define LB_CONST(type, name, value) const type name = value;
#endif

// Binding points shared by the pool (C++) and every shader that samples it.
LB_CONST(int, LB_BRICK_POOL_BINDING, 0)
LB_CONST(int, LB_SCALAR_ATLAS_UNIT, 0)
LB_CONST(int, LB_GRADIENT_ATLAS_UNIT, 1)
LB_CONST(int, LB_LABEL_ATLAS_UNIT, 2)
LB_CONST(int, LB_CELL_BOX_BINDING, 5)  // storage buffer: LB_CELL_BOXES_PER_SLOT ints per slot
// Per octant of a slot's brick (loader::OctantCellBoxes, octant o = x | y << 1 | z << 2), the
// cells that may be visible lie in the box lo..hi (inclusive, cell indices of
// loader/EmptySpaceCells.h): lo.x | lo.y << 4 | lo.z << 8 | hi.x << 12 | hi.y << 16 | hi.z << 20;
// LB_NO_VISIBLE_CELL when none may be.
LB_CONST(int, LB_CELL_BOXES_PER_SLOT, 8)
LB_CONST(int, LB_NO_VISIBLE_CELL, -1)
LB_CONST(int, LB_FREE_SLOT, -1)

/// Pool-wide facts, at the head of the pool's storage buffer.
struct PoolHeader {
    ivec4 atlasSize;     // xyz: atlas texels per axis; w: samples per slot edge, B + 2
    ivec4 slotGrid;      // xyz: slots per axis; w: slot count
    // Stored scalar = texel * x + y (undoes the normalised format, see BrickPool.h);
    // real value = stored * z + w (the store's rescale slope and intercept).
    vec4 scalarDecode;
    ivec4 cells;  // x: cell edge in voxels; y: cells per brick edge (EmptySpaceCells.h)
};

/// One slot of the pool: which brick it holds and where that brick's samples are.
struct BrickInfo {
    ivec4 atlasOrigin;   // xyz: the slot's first texel (its apron corner); w: node or LB_FREE_SLOT
    ivec4 brick;         // xyz: brick coordinates at its level; w: level
    vec4 range;          // x, y: min, max stored scalar, apron included; z: gradientMax; w: 0
};

#ifdef __cplusplus
static_assert(sizeof(ivec4) == 16 && alignof(ivec4) == 16);
static_assert(LB_CELL_BOXES_PER_SLOT == 8, "raycast.comp reads a slot's boxes as two ivec4");
static_assert(sizeof(PoolHeader) == 64);
static_assert(offsetof(PoolHeader, atlasSize) == 0);
static_assert(offsetof(PoolHeader, slotGrid) == 16);
static_assert(offsetof(PoolHeader, scalarDecode) == 32);
static_assert(offsetof(PoolHeader, cells) == 48);
static_assert(sizeof(BrickInfo) == 48);
static_assert(offsetof(BrickInfo, atlasOrigin) == 0);
static_assert(offsetof(BrickInfo, brick) == 16);
static_assert(offsetof(BrickInfo, range) == 32);
}  // namespace lightbox::gl::layout
#endif
#undef LB_CONST

#endif
