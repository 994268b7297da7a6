#version 450 core
#extension GL_ARB_shader_ballot : enable
/// @brief The stackless GPU ray caster, assembled at compile time from three pieces: a ray
/// model (rays_*.glsl, LB_RAYS), the leaf walk (leaf_walk.glsl) and a mode (mode_*.glsl,
/// LB_MODE), as ReferenceRenderer.cpp has one function per mode. Mirrors the CPU reference.
#include "caster_common.glsl"

// Tuning (gl::CasterTuning, picked from the GL capabilities): the square tile one workgroup
// casts, the invocations per subgroup packed into one pixel block (0: the driver's),
// whether workgroups visit tiles in a strided order, and DVR's paired samples.
#ifndef LB_TILE_EDGE
#define LB_TILE_EDGE 16
#endif
#ifndef LB_SIMD_LANES
#define LB_SIMD_LANES 0
#endif
#ifndef LB_STRIDED_TILES
#define LB_STRIDED_TILES 1
#endif
#ifndef LB_PAIRED_SAMPLES
#define LB_PAIRED_SAMPLES 1
#endif
layout(local_size_x = LB_TILE_EDGE, local_size_y = LB_TILE_EDGE, local_size_z = 1) in;

#if LB_MODE == LB_MODE_DVR
#include "mode_dvr.glsl"
#elif LB_MODE == LB_MODE_MIP
#include "mode_mip.glsl"
#elif LB_MODE == LB_MODE_XRAY
#include "mode_xray.glsl"
#elif LB_MODE == LB_MODE_ISO
#include "mode_iso.glsl"
#elif LB_MODE == LB_MODE_LABELS
#include "mode_labels.glsl"
#elif LB_MODE == LB_MODE_ENDOSCOPY
#include "mode_endoscopy.glsl"
#else
#error "unknown LB_MODE"
#endif

#include "leaf_walk.glsl"

#if LB_RAYS == LB_RAYS_AFFINE
#include "rays_affine.glsl"
#elif LB_RAYS == LB_RAYS_LENTICULAR
#include "rays_lenticular.glsl"
#elif LB_RAYS == LB_RAYS_ENDOSCOPE
#include "rays_endoscope.glsl"
#else
#error "unknown LB_RAYS"
#endif

// Each subgroup of n consecutive invocations renders a block of w x n/w pixels of the
// workgroup's tile, w = 2^floor(log2(n) / 2) (2x4 for llvmpipe's 8), not a row: its rays
// cross the same leaves and terminate together, so fewer lanes idle under the mask (about 10%
// less time on llvmpipe). With LB_STRIDED_TILES, tiles go in a strided order
// (RaycastParams.tileStride): llvmpipe gives each thread one contiguous run of workgroups,
// which would otherwise be one band of the image.
ivec2 pixelOfInvocation() {
#if LB_SIMD_LANES == 0 && defined(GL_ARB_shader_ballot)
    int lanes = int(gl_SubGroupSizeARB);
#elif LB_SIMD_LANES == 0
    int lanes = 32;
#else
    int lanes = LB_SIMD_LANES;
#endif
    const int edge = LB_TILE_EDGE;
    if (lanes < 1 || lanes > edge * edge || (lanes & (lanes - 1)) != 0) lanes = 1;  // rows
    int width = min(edge, 1 << (findMSB(lanes) / 2));
    int height = lanes / width, blocksPerRow = edge / width;
    int i = int(gl_LocalInvocationIndex), lane = i % lanes, block = i / lanes;
    uint w = gl_WorkGroupID.y * uint(P.tilesX) + gl_WorkGroupID.x;
#if LB_STRIDED_TILES
    uint n = uint(P.tilesX * P.tilesY);
    int tile = int((w * uint(P.tileStride)) % n);
#else
    int tile = int(w);
#endif
    return ivec2(tile % P.tilesX, tile / P.tilesX) * edge +
           ivec2((block % blocksPerRow) * width + lane % width,
                 (block / blocksPerRow) * height + lane / width);
}

void main() {
    ivec3 g = ivec3(pixelOfInvocation(), gl_GlobalInvocationID.z);
    gRealScale = lbPool.scalarDecode.x * lbPool.scalarDecode.z;
    gRealOffset = lbPool.scalarDecode.y * lbPool.scalarDecode.z + lbPool.scalarDecode.w;
    if (g.x >= P.imageWidth || g.y >= P.imageHeight || g.z >= P.imageCount) return;
    int at = (g.z * P.imageHeight + g.y) * P.imageWidth + g.x;
    gDepthLimit = kInf;
#if (LB_FLAGS & LB_FLAG_DEPTH_LIMIT) != 0
    float limit = depthIn[at];
    if (limit >= 0.0) gDepthLimit = limit;
#endif
    Result r = castPixel(g);
    results[at].color = r.color;
    results[at].valueDepthHit = vec4(r.value, r.depth, r.hit ? 1.0 : 0.0, float(r.samples));
}
