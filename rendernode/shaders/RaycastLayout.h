/// @brief The ray caster's uniform block and buffers: one text read by C++ and GLSL.
// GLSL includes this through gl::ShaderLibrary; C++ through "shaders/RaycastLayout.h" after
// "shaders/BrickPoolLayout.h" (which defines the std430/std140-aligned ivec4 and vec4).
#ifndef LIGHTBOX_SHADERS_RAYCAST_LAYOUT_H
#define LIGHTBOX_SHADERS_RAYCAST_LAYOUT_H

#ifdef __cplusplus
// Include "shaders/BrickPoolLayout.h" first (the shader library would follow an #include here).
namespace lightbox::gl::layout {
#define LB_CONST(type, name, value) inline constexpr type name = value;
#else
#define LB_CONST(type, name, value) const type name = value;
#endif

LB_CONST(int, LB_RAYCAST_PARAMS_BINDING, 0)   // uniform block
LB_CONST(int, LB_RAY_FRAMES_BINDING, 1)       // storage buffers from here
LB_CONST(int, LB_TRANSFER_FUNCTION_BINDING, 2)
LB_CONST(int, LB_LABEL_STYLES_BINDING, 3)
LB_CONST(int, LB_RAY_RESULTS_BINDING, 4)
LB_CONST(int, LB_OCTREE_INDEX_UNIT, 3)        // isamplerBuffer of the octree index
LB_CONST(int, LB_TF_TABLE_UNIT, 4)            // samplerBuffer: (levels + 1) rows of the TF table
// Texels per row of the TF table: the fewest of 4096, 8192 or 16384 that hold the function
// closely enough (VolumeRenderer; fewer texels stay in the CPU caches).
LB_CONST(int, LB_TF_TABLE_MIN_SIZE, 4096)
LB_CONST(int, LB_TF_TABLE_MAX_SIZE, 16384)
LB_CONST(int, LB_MAX_CLIP_PLANES, 8)
// A workgroup casts one square tile of pixels, this many per edge (a power of 2). GPUs take
// 16; CPU rasterizers such as llvmpipe, which run each workgroup whole on one thread, take 32
// (3-5% faster there). VolumeRenderer passes its choice to the shader as LB_TILE_EDGE.
LB_CONST(int, LB_RAYCAST_TILE_EDGE, 16)
LB_CONST(int, LB_RAYCAST_TILE_EDGE_CPU, 32)

// Modes, as display::RenderMode orders them.
LB_CONST(int, LB_MODE_DVR, 0)
LB_CONST(int, LB_MODE_MIP, 1)
LB_CONST(int, LB_MODE_XRAY, 2)
LB_CONST(int, LB_MODE_ISO, 3)
LB_CONST(int, LB_MODE_LABELS, 4)

// RaycastParams.modeInfo.w bits.
LB_CONST(int, LB_FLAG_STORED_GRADIENTS, 1)
LB_CONST(int, LB_FLAG_BOUNDARY_ENHANCEMENT, 2)
LB_CONST(int, LB_FLAG_VIEW_DEPENDENT, 4)
LB_CONST(int, LB_FLAG_LENTICULAR, 8)
LB_CONST(int, LB_FLAG_SHADED, 16)  // diffuse or specular light: the gradient matters
LB_CONST(int, LB_FLAG_TF_TABLE, 32)  // the table reproduces the function: no per-sample scan
LB_CONST(int, LB_FLAG_TF_CORRECTED, 64)  // DVR without modulation: table rows per level hold
                                         // alpha corrected for a full step
LB_CONST(int, LB_FLAG_SKIP_CELLS, 128)   // DVR, iso, labels: each leaf's samples clipped to
                                         // the hull of its brick octants' visible cells

/// Per frame: everything rendering::RenderSetup holds, in float.
struct RaycastParams {
    vec4 worldToVoxel[3];     // rows of the affine world mm -> level-0 voxel map
    vec4 gradientToWorld[3];  // rows of (model * D)^-T: stored axis gradients -> world
    ivec4 volume;             // xyz: level-0 dims; w: brick size B
    ivec4 modeInfo;           // x: mode; y: clip planes; z: transfer-function points; w: flags
    vec4 step;                // x: level-0 step (mm); y: voxel mm; z: early termination; w: iso
    vec4 shading;             // ambient, diffuse, specular, shininess
    vec4 boundary;            // kc, ks, ke, gradient scale
    vec4 viewDependent;       // kc, ks, ke, 0
    vec4 isoColor;            // rgb, 0
    vec4 opaqueRange;         // x, y: real values where the transfer function has alpha > 0
    vec4 tfTable;             // x, y: table coordinate = value * x + y; z: rows; w: texels per row
    vec4 clipPlanes[8];       // world: xyz normal, w offset; keeps dot(n, p) + w >= 0
    ivec4 image;              // x, y: image size; z: images in this dispatch; w: label styles
    vec4 lenticular[3];       // dp, lens pitch, gap, views | dis, slant, offset px, width |
                              // height, 0, 0, 0
    ivec4 tiles;              // x: tile stride (coprime with y * z); y, z: tiles per image
                              // along x and y; w: 0
};

/// One image's affine ray model (raycast::RayFrame); o0.w is tMin (-1e30 for MCOP lines).
struct RayFrameGpu {
    vec4 o0, ox, oy, d0, dx, dy;
};

struct TfPointGpu {
    vec4 rgba;
    vec4 value;  // x
};

/// What one ray gives back (raycast::RayResult): premultiplied colour, then value, depth, hit
/// and the number of volume samples it took.
struct RayResultGpu {
    vec4 color;
    vec4 valueDepthHit;
};

#ifdef __cplusplus
static_assert(sizeof(RaycastParams) ==
              16 * (3 + 3 + 1 + 1 + 1 + 1 + 1 + 1 + 1 + 1 + 1 + 8 + 1 + 3 + 1));
static_assert(sizeof(RayFrameGpu) == 96 && sizeof(TfPointGpu) == 32 && sizeof(RayResultGpu) == 32);
}  // namespace lightbox::gl::layout
#endif
#undef LB_CONST

#endif
