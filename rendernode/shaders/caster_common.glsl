/// @brief What every part of the ray caster shares: the parameter block and buffers, the
/// transfer function, shading, and one leaf's brick in texture space.
#include "brick_pool.glsl"
#include "RaycastLayout.h"
#include "octree_index.glsl"

layout(std140, binding = LB_RAYCAST_PARAMS_BINDING) uniform RaycastBlock { RaycastParams P; };
layout(std430, binding = LB_RAY_FRAMES_BINDING) readonly buffer FrameBlock { RayFrameGpu frames[]; };
layout(std430, binding = LB_TRANSFER_FUNCTION_BINDING) readonly buffer TfBlock { TfPointGpu tf[]; };
layout(std430, binding = LB_LABEL_STYLES_BINDING) readonly buffer LabelBlock { vec4 labelRgba[]; };
layout(std430, binding = LB_RAY_RESULTS_BINDING) writeonly buffer ResultBlock { RayResultGpu results[]; };
#if (LB_FLAGS & LB_FLAG_DEPTH_LIMIT) != 0
layout(std430, binding = LB_DEPTH_IN_BINDING) readonly buffer DepthInBlock { float depthIn[]; };
#endif

const float kInf = 1.0 / 0.0;

// The mode, ray model and feature flags are compile-time constants (one program per
// combination): on SIMD CPUs such as llvmpipe both sides of a branch run under a mask, so a
// runtime switch would pay for every mode's shading on every sample.
#ifndef LB_MODE
#define LB_MODE LB_MODE_DVR
#endif
#ifndef LB_RAYS
#define LB_RAYS LB_RAYS_AFFINE
#endif
#ifndef LB_FLAGS
#define LB_FLAGS 0
#endif
const int kFlags = LB_FLAGS;

struct Result {
    vec4 color;
    float value, depth;
    bool hit;
    int samples;  // volume samples taken (benchmarks' samples per second)
};

vec3 toVoxelPoint(vec3 p) {
    vec4 q = vec4(p, 1.0);
    return vec3(dot(P.worldToVoxel[0], q), dot(P.worldToVoxel[1], q), dot(P.worldToVoxel[2], q));
}
vec3 toVoxelVector(vec3 v) {
    return vec3(dot(P.worldToVoxel[0].xyz, v), dot(P.worldToVoxel[1].xyz, v),
                dot(P.worldToVoxel[2].xyz, v));
}

// Ray.cpp clipAxis: an exactly zero component is decided by position alone.
void clipAxis(float o, float d, float lo, float hi, inout float t0, inout float t1) {
    if (d == 0.0) {
        if (o < lo || o > hi) { t0 = kInf; t1 = -kInf; }
        return;
    }
    float a = (lo - o) / d, b = (hi - o) / d;
    t0 = max(t0, min(a, b));
    t1 = min(t1, max(a, b));
}

// Piecewise linear over the points; a step (equal values) resolves to its right side. A table
// of P.tfTableTexels texels per row, read nearest, holds it closely enough wherever no segment
// is steep on the texel scale (raycast::TransferTable decides); otherwise a scan over every
// segment, with the same index in every lane, which SIMD CPUs run faster than a diverging
// binary search.
layout(binding = LB_TF_TABLE_UNIT) uniform samplerBuffer tfTable;

// The table's entry at texel * scale + offset (read nearest) of the row from `rowStart`: from a
// real value with the table's own scale, or straight from an atlas texel with the decode folded in.
vec4 tfAtTexel(float texel, float scale, float offset, int rowStart) {
    return texelFetch(tfTable, rowStart + clamp(int(texel * scale + offset), 0, P.tfTableTexels - 1));
}

// Row r of the table: rows below the last hold alpha already corrected for a full step at
// level r; the last row holds the function itself (raycast::buildTransferTable).
vec4 sampleTf(float value, int row) {
    if ((kFlags & LB_FLAG_TF_TABLE) != 0)
        return tfAtTexel(value, P.tfTableScale, P.tfTableOffset, row * P.tfTableTexels);
    int n = P.tfPointCount;
    vec4 c = tf[0].rgba;
    for (int i = 1; i < n; ++i) {
        float a = tf[i - 1].value.x, b = tf[i].value.x;
        if (value >= b) c = tf[i].rgba;
        else if (value >= a) c = mix(tf[i - 1].rgba, tf[i].rgba, (value - a) / (b - a));
    }
    return c;
}

// Two-sided Phong with a headlight along -dir; a zero gradient leaves the colour unshaded.
vec4 shade(vec4 c, vec3 g, vec3 dir) {
    if ((kFlags & LB_FLAG_SHADED) == 0) return vec4(c.rgb * P.ambient, c.a);
    float len = length(g);
    if (!(len > 1e-12)) return c;
    float ndl = abs(dot(g, dir)) / len;
    float spec = P.specular * pow(ndl, P.shininess);
    float k = P.ambient + P.diffuse * ndl;
    return vec4(c.rgb * k + spec, c.a);
}

// Real value = atlas texel * gRealScale + gRealOffset (the pool's decode and the rescale).
float gRealScale, gRealOffset;
// Where this pixel's rays end (a pass over a previous one's depth; +inf without).
float gDepthLimit;

// One leaf's brick in texture space: level-0 voxel p0 -> atlas coordinate p0 * tScale +
// tOffset, shared by the scalar, gradient and label atlases (same layout). Along a ray that
// is one multiply-add per sample. The sample loops need no clamp (their midpoints lie in the
// leaf); texCoord's keeps the one-off reads (entry, bisection, cut last step) in the slot.
struct BrickRef {
    int slot, level;
    float scale;  // 2^-level
    vec3 tScale, tOffset;
    vec3 tLo, tHi;  // the slot's first and last sample centres, apron included
    // Level-0 voxel p0 -> cell coordinate p0 * cScale + cOffset of the brick's cells
    // (EmptySpaceCells.h): cell c spans [c, c + 1), the cell of the sample's nearest voxel.
    vec3 cScale, cOffset;
};

BrickRef brickRef(int slot) {
    BrickRef b;
    b.slot = slot;
    ivec4 info = lbBricks[slot].brick;
    b.level = info.w;
    b.scale = exp2(-float(info.w));
    vec3 atlas = vec3(lbPool.atlasSize.xyz);
    vec3 origin = vec3(lbBricks[slot].atlasOrigin.xyz);
    // Sample coordinate s = (p0 + 0.5) 2^-l - 0.5 - brick B + 1; texel centre origin + s + 0.5.
    b.tScale = vec3(b.scale) / atlas;
    b.tOffset = (origin + 0.5 * b.scale + 1.0 - vec3(info.xyz * P.brickSize)) / atlas;
    b.tLo = (origin + 0.5) / atlas;
    b.tHi = (origin + float(P.brickSize) + 1.5) / atlas;
    // Cell = (level voxel - brick * B + 0.5) / cell edge, level voxel = (p0 + 0.5) 2^-l - 0.5.
    float cellEdge = float(lbPool.cells.x);
    b.cScale = vec3(b.scale / cellEdge);
    b.cOffset = (vec3(0.5 * b.scale) - vec3(info.xyz * P.brickSize)) / cellEdge;
    return b;
}

vec3 texCoord(BrickRef b, vec3 p0) { return clamp(p0 * b.tScale + b.tOffset, b.tLo, b.tHi); }

float realAt(vec3 t) { return textureLod(lbScalarAtlas, t, 0.0).r * gRealScale + gRealOffset; }

// The world gradient at atlas coordinate t: stored Sobel gradients (direction filtered, log
// magnitude filtered), or central differences of the trilinear field when none are stored.
vec3 worldGradient(BrickRef b, vec3 t) {
    if ((kFlags & LB_FLAG_STORED_GRADIENTS) != 0) {
        vec4 gt = textureLod(lbGradientAtlas, t, 0.0);
        float len = length(gt.xyz);
        float code = gt.w * 127.0;
        if (!(len > 0.0) || !(code > 0.0)) return vec3(0.0);
        // Shading needs the direction only; the magnitude (an exp2) only boundary enhancement.
        vec3 g = (kFlags & LB_FLAG_BOUNDARY_ENHANCEMENT) != 0
                     ? gt.xyz * (exp2((code - 64.0) * 0.25) / len)
                     : gt.xyz;
        return vec3(dot(P.gradientToWorld[0].xyz, g), dot(P.gradientToWorld[1].xyz, g),
                    dot(P.gradientToWorld[2].xyz, g));
    }
    vec3 hs = 0.5 / vec3(lbPool.atlasSize.xyz);
    vec3 g = vec3(realAt(clamp(t + vec3(hs.x, 0, 0), b.tLo, b.tHi)) -
                      realAt(clamp(t - vec3(hs.x, 0, 0), b.tLo, b.tHi)),
                  realAt(clamp(t + vec3(0, hs.y, 0), b.tLo, b.tHi)) -
                      realAt(clamp(t - vec3(0, hs.y, 0), b.tLo, b.tHi)),
                  realAt(clamp(t + vec3(0, 0, hs.z), b.tLo, b.tHi)) -
                      realAt(clamp(t - vec3(0, 0, hs.z), b.tLo, b.tHi))) * b.scale;
    // d f / d world = J^T d f / d voxel, J the linear part of world -> voxel.
    return g.x * P.worldToVoxel[0].xyz + g.y * P.worldToVoxel[1].xyz + g.z * P.worldToVoxel[2].xyz;
}

uint labelAt(vec3 t) {
    return texelFetch(lbLabelAtlas, ivec3(floor(t * vec3(lbPool.atlasSize.xyz))), 0).r;
}

/// A ray in the volume: world direction, level-0 voxel origin and direction, and the span
/// [t0, t1] (world mm) left by the clip planes and the volume box.
struct CastRay {
    vec3 dir, ov, dv;
    float t0, t1;
};

/// Where the leaf walk stands: steps of h from tBase (k of them taken on the current
/// level's grid), the last slot sampled and the last leaf's slot, termination, samples.
struct Walk {
    float h, tBase;
    int k;
    int lastSlot, finalSlot;
    bool done;
    int samples;
};
