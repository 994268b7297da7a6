#version 450 core
#extension GL_ARB_shader_ballot : enable
/// @brief The stackless GPU ray caster: per-image ray set-up, octree-index walk with ropes,
/// per-level steps with opacity correction, early termination. Mirrors ReferenceRenderer.cpp.
// Samples sit on one grid along the ray: midpoints of steps h = (level-0 step) * 2^level, where
// level is that of the brick sampled. While the level stays the same the grid is the CPU
// reference's, so at full quality both take the same samples. Leaves with nothing to sample
// (transparent, culled) are skipped whole.
#include "brick_pool.glsl"
#include "RaycastLayout.h"
#include "octree_index.glsl"

// Square tiles of LB_TILE_EDGE (VolumeRenderer's casterTileEdge): 4x16 and, on llvmpipe,
// 64x16 were no faster.
#ifndef LB_TILE_EDGE
#define LB_TILE_EDGE LB_RAYCAST_TILE_EDGE
#endif
layout(local_size_x = LB_TILE_EDGE, local_size_y = LB_TILE_EDGE, local_size_z = 1) in;

layout(std140, binding = LB_RAYCAST_PARAMS_BINDING) uniform RaycastBlock { RaycastParams P; };
layout(std430, binding = LB_RAY_FRAMES_BINDING) readonly buffer FrameBlock { RayFrameGpu frames[]; };
layout(std430, binding = LB_TRANSFER_FUNCTION_BINDING) readonly buffer TfBlock { TfPointGpu tf[]; };
layout(std430, binding = LB_LABEL_STYLES_BINDING) readonly buffer LabelBlock { vec4 labelRgba[]; };
layout(std430, binding = LB_RAY_RESULTS_BINDING) writeonly buffer ResultBlock { RayResultGpu results[]; };

const float kInf = 1.0 / 0.0;

// The mode and feature flags are compile-time constants (one program per combination): on
// SIMD CPUs such as llvmpipe both sides of a branch run under a mask, so a runtime switch
// would pay for every mode's shading on every sample.
#ifndef LB_MODE
#define LB_MODE LB_MODE_DVR
#endif
#ifndef LB_FLAGS
#define LB_FLAGS 0
#endif
// Invocations per subgroup (they run in lockstep); 0: the driver's.
#ifndef LB_SIMD_LANES
#define LB_SIMD_LANES 0
#endif
const int kMode = LB_MODE;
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
// of P.tfTable.w texels per row, read nearest, holds it closely enough wherever no segment is
// steep on the texel scale (VolumeRenderer decides); otherwise a scan over every segment, with the
// same index in every lane, which SIMD CPUs run faster than a diverging binary search.
layout(binding = LB_TF_TABLE_UNIT) uniform samplerBuffer tfTable;

// The table's entry at texel * scale + offset (read nearest) of the row from `rowStart`: from a
// real value with the table's own scale, or straight from an atlas texel with the decode folded in.
vec4 tfAtTexel(float texel, float scale, float offset, int rowStart) {
    return texelFetch(tfTable,
                      rowStart + clamp(int(texel * scale + offset), 0, int(P.tfTable.w) - 1));
}

// Row r of the table: rows below the last hold alpha already corrected for a full step at
// level r; the last row holds the function itself (see VolumeRenderer).
vec4 sampleTf(float value, int row) {
    if ((kFlags & LB_FLAG_TF_TABLE) != 0)
        return tfAtTexel(value, P.tfTable.x, P.tfTable.y, row * int(P.tfTable.w));
    int n = P.modeInfo.z;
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
    if ((kFlags & LB_FLAG_SHADED) == 0) return vec4(c.rgb * P.shading.x, c.a);
    float len = length(g);
    if (!(len > 1e-12)) return c;
    float ndl = abs(dot(g, dir)) / len;
    float spec = P.shading.z * pow(ndl, P.shading.w);
    float k = P.shading.x + P.shading.y * ndl;
    return vec4(c.rgb * k + spec, c.a);
}

// Real value = atlas texel * gRealScale + gRealOffset (the pool's decode and the rescale).
float gRealScale, gRealOffset;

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
    b.tOffset = (origin + 0.5 * b.scale + 1.0 - vec3(info.xyz * P.volume.w)) / atlas;
    b.tLo = (origin + 0.5) / atlas;
    b.tHi = (origin + float(P.volume.w) + 1.5) / atlas;
    // Cell = (level voxel - brick * B + 0.5) / cell edge, level voxel = (p0 + 0.5) 2^-l - 0.5.
    float cellEdge = float(lbPool.cells.x);
    b.cScale = vec3(b.scale / cellEdge);
    b.cOffset = (vec3(0.5 * b.scale) - vec3(info.xyz * P.volume.w)) / cellEdge;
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

// Widens [hullIn, hullOut] by the span within [tIn, tOut] of the ray c0 + t / inv through an
// octant's box of visible cells (packed as LB_CELL_BOX_BINDING says; cell c spans [c, c + 1)).
// Straight-line code: SIMD CPUs would run a loop's body for every lane anyway.
void octantSpan(int box, vec3 c0, vec3 inv, float tIn, float tOut, inout float hullIn,
                inout float hullOut) {
    vec3 cLo = vec3(ivec3(box, box >> 4, box >> 8) & 15);
    vec3 cHi = vec3(ivec3(box >> 12, box >> 16, box >> 20) & 15) + 1.0;
    vec3 ta = (cLo - c0) * inv, tz = (cHi - c0) * inv;
    vec3 lo = min(ta, tz), hi = max(ta, tz);
    float a = max(max(lo.x, lo.y), max(lo.z, tIn)), z = min(min(hi.x, hi.y), min(hi.z, tOut));
    bool widen = box != LB_NO_VISIBLE_CELL && z > a;
    hullIn = widen ? min(hullIn, a) : hullIn;
    hullOut = widen ? max(hullOut, z) : hullOut;
}

Result trace(vec3 origin, vec3 dir, float tMin) {
    Result r;
    r.color = vec4(0.0);
    r.value = 0.0;
    r.depth = 0.0;
    r.hit = false;
    r.samples = 0;
    float t0 = tMin, t1 = kInf;
    for (int i = 0; i < P.modeInfo.y; ++i) {
        vec4 pl = P.clipPlanes[i];
        float num = dot(pl.xyz, origin) + pl.w, den = dot(pl.xyz, dir);
        if (den == 0.0) {
            if (num < 0.0) return r;
        } else if (den > 0.0) {
            t0 = max(t0, -num / den);
        } else {
            t1 = min(t1, -num / den);
        }
    }
    vec3 ov = toVoxelPoint(origin), dv = toVoxelVector(dir);
    ivec3 dims = P.volume.xyz;
    int B = P.volume.w;
    vec3 volLo = vec3(-0.5), volHi = vec3(dims) - 0.5;
    clipAxis(ov.x, dv.x, volLo.x, volHi.x, t0, t1);
    clipAxis(ov.y, dv.y, volLo.y, volHi.y, t0, t1);
    clipAxis(ov.z, dv.z, volLo.z, volHi.z, t0, t1);
    if (!(t0 <= t1)) return r;

    const int mode = kMode;
    // Steps of the level-0 step from the entry, the last one cut at the exit (as the CPU
    // reference marches), so a full step's opacity correction is a constant per level.
    float dt0 = max(P.step.x, (t1 - t0) * 1e-9);
    float invVoxel = 1.0 / P.step.y;
    const bool corrected = (kFlags & LB_FLAG_TF_CORRECTED) != 0;
    int rawRow = int(P.tfTable.z) - 1;
    int finalSlot = -1;

    float sum = 0.0, best = -kInf, bestT = t0;
    vec3 rgb = vec3(0.0);
    float alpha = 0.0, firstT = 0.0;
    bool any = false;
    float isoPrevT = t0, isoPrevF = 0.0;
    bool isoStarted = false, isoFound = false;
    float isoBracketT = 0.0;
    bool isoBracketed = false;  // false with isoFound: the hit is the entry point itself
    int lastSlot = -1;

    float h = 0.0, tBase = t0;
    int k = 0;
    ivec4 head;
    int at = lbIndexDescend(0, clamp(ov + dv * t0, volLo, volHi), dims, B, head);
    float tCur = t0;
    bool done = false;
    for (int leafStep = 0; leafStep < 4096 && !done; ++leafStep) {
        vec3 lo, hi;
        lbIndexBox(head, dims, B, lo, hi);
        float tExit = kInf;
        int exitAxis = -1;
        for (int a = 0; a < 3; ++a) {
            if (dv[a] == 0.0) continue;
            float t = ((dv[a] > 0.0 ? hi[a] : lo[a]) - ov[a]) / dv[a];
            if (t < tExit) { tExit = t; exitAxis = a; }
        }
        float tb = min(tExit, t1);
        int slot = head.y;
        // MIP: a brick whose maximum (apron included) cannot beat the best so far is skipped.
        if (mode == LB_MODE_MIP && slot >= 0 &&
            lbBricks[slot].range.y * lbPool.scalarDecode.z + lbPool.scalarDecode.w <= best)
            slot = -1;
        if (slot >= 0 && tb > tCur) {
            BrickRef b = brickRef(slot);
            float hLeaf = dt0 * exp2(float(b.level));
            if (hLeaf != h) {  // a new level: a new grid from the end of the last step
                tBase += float(k) * h;
                k = 0;
                h = hLeaf;
            }
            // Skip grid steps wholly before the leaf (after a skipped leaf).
            k = max(k, int(ceil((tCur - tBase) / h - 0.5)));
            if (mode == LB_MODE_ISO && !isoStarted) {
                isoStarted = true;
                isoPrevT = t0;
                isoPrevF = realAt(texCoord(b, ov + dv * t0));
                if (isoPrevF >= P.step.w) { isoFound = true; bestT = t0; lastSlot = slot; done = true; }
            }
            // Samples whose midpoint lies in this leaf; the leaf holding t1 takes the rest.
            vec3 tRay0 = ov * b.tScale + b.tOffset, tRayD = dv * b.tScale;
            // With corrected alpha the loop takes full steps only; the cut last step follows
            // the walk, so no sample in the loop pays for a pow.
            int kEnd = tb >= t1 ? (corrected ? int(floor((t1 - tBase) / h))
                                             : int(ceil((t1 - tBase) / h)))
                                : int(ceil((tb - tBase) / h - 0.5));
            // Outside the boxes of its visible cells a leaf has no sample with any opacity (DVR),
            // at the iso value or of a visible label: the loop covers their hull only, and the
            // walk resumes after the leaf as if it had taken every sample.
            int kLeafEnd = kEnd;
            if ((kFlags & LB_FLAG_SKIP_CELLS) != 0 &&
                (mode == LB_MODE_DVR || mode == LB_MODE_ISO || mode == LB_MODE_LABELS)) {
                float tIn = tCur, tOut = tb;
                // The hull of the ray's spans through its octants' boxes of visible cells
                // (cell coordinates), one box per octant: a single box for the brick would keep
                // the air in one corner when tissue fills the opposite one. A ray parallel to an
                // axis gets a vast finite slope: a plane it does not lie on is met at +-1e30, one
                // it lies on at 0, which keeps the cell above (a sample on a face between cells is
                // invisible when either is: each cell's range holds one voxel beyond it).
                vec3 c0 = ov * b.cScale + b.cOffset, cd = dv * b.cScale;
                vec3 inv = 1.0 / mix(cd, vec3(1e-30), equal(cd, vec3(0.0)));
                float hullIn = kInf, hullOut = -kInf;
                ivec4 lower = lbCellBoxes[2 * slot], upper = lbCellBoxes[2 * slot + 1];
                octantSpan(lower.x, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(lower.y, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(lower.z, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(lower.w, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(upper.x, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(upper.y, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(upper.z, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(upper.w, c0, inv, tIn, tOut, hullIn, hullOut);
                tIn = hullIn;
                tOut = hullOut;
                if (tOut > tIn) {
                    // A cut last step's midpoint lies before its grid midpoint: without the
                    // correction's full steps, a step is kept while it starts inside the box.
                    k = min(kEnd, max(k, int(ceil((tIn - tBase) / h - 0.5))));
                    kEnd = min(kEnd, int(ceil((tOut - tBase) / h - (corrected ? 0.5 : 0.0))));
                } else {
                    k = kEnd;
                }
            }
            int kFirst = k;
            // Unshaded, unmodulated DVR: two samples per iteration (half the loop's overhead
            // on SIMD CPUs); the second adds nothing once the first reached the termination.
            const bool pairs = mode == LB_MODE_DVR && corrected &&
                               (kFlags & (LB_FLAG_SHADED | LB_FLAG_BOUNDARY_ENHANCEMENT |
                                          LB_FLAG_VIEW_DEPENDENT)) == 0;
            if (pairs) {
                float et = P.step.z, ambient = P.shading.x;  // unlit: shade() is c.rgb * ambient
                // Sample k's texture coordinate, and its table texel straight from the atlas
                // texel (corrected alpha implies the table): fewer operations per sample.
                vec3 s0 = tRay0 + tRayD * (tBase + 0.5 * h), ds = tRayD * h;
                float tfScale = gRealScale * P.tfTable.x;
                float tfOffset = gRealOffset * P.tfTable.x + P.tfTable.y;
                int tfRow = b.level * int(P.tfTable.w);
                // An odd last sample rides as a pair's second with weight 0 (its read may fall
                // past the slot, and is dropped): a loop for it alone would run (masked) once
                // per leaf on SIMD CPUs.
                for (; k < kEnd && !done; k += 2) {
                    vec3 sA = s0 + ds * float(k);
                    vec4 cA = tfAtTexel(textureLod(lbScalarAtlas, sA, 0.0).r, tfScale, tfOffset, tfRow);
                    vec4 cB = tfAtTexel(textureLod(lbScalarAtlas, sA + ds, 0.0).r, tfScale, tfOffset,
                                        tfRow);
                    float wtA = (1.0 - alpha) * cA.a;
                    rgb += (wtA * ambient) * cA.rgb;
                    alpha += wtA;
                    float wtB = alpha >= et || k + 1 >= kEnd ? 0.0 : (1.0 - alpha) * cB.a;
                    rgb += (wtB * ambient) * cB.rgb;
                    alpha += wtB;
                    done = alpha >= et;
                }
                k = min(k, kEnd);
            }
            for (; !pairs && k < kEnd && !done; ) {
                float ts = tBase + float(k) * h;
                // Corrected DVR takes full steps only; other modes also the cut last one.
                float w = corrected ? h : min(h, t1 - ts);
                if (!corrected && !(w > 0.0)) break;
                float tm = ts + 0.5 * w;
                vec3 s = tRay0 + tRayD * tm;
                ++k;
                if (mode == LB_MODE_XRAY) {
                    sum += realAt(s) * w;
                } else if (mode == LB_MODE_MIP) {
                    float f = realAt(s);
                    if (f > best) { best = f; bestT = tm; }
                } else if (mode == LB_MODE_ISO) {
                    float f = realAt(s);
                    if (f >= P.step.w) {
                        // Bracketed: the bisection runs once after the walk (a loop in here
                        // would run masked on every sample of a SIMD CPU).
                        isoBracketT = tm;
                        isoBracketed = true;
                        isoFound = true;
                        lastSlot = slot;
                        done = true;
                    } else {
                        isoPrevT = tm;
                        isoPrevF = f;
                    }
                } else if (mode == LB_MODE_DVR) {
                    float f = realAt(s);
                    // (The table is exactly 0 there already.)
                    if (!corrected && (f < P.opaqueRange.x || f > P.opaqueRange.y)) continue;
                    vec4 c = sampleTf(f, corrected ? b.level : rawRow);
                    if (!(c.a > 0.0)) continue;
                    // Unlit and unmodulated: no gradient is read at all.
                    const bool needsGradient =
                        (kFlags & (LB_FLAG_SHADED | LB_FLAG_BOUNDARY_ENHANCEMENT |
                                   LB_FLAG_VIEW_DEPENDENT)) != 0;
                    vec3 g = needsGradient ? worldGradient(b, s) : vec3(0.0);
                    float a0 = c.a;
                    if ((kFlags & LB_FLAG_BOUNDARY_ENHANCEMENT) != 0) {
                        float x = min(1.0, length(g) / P.boundary.w);
                        a0 *= P.boundary.x + P.boundary.y * pow(x, P.boundary.z);
                    }
                    if ((kFlags & LB_FLAG_VIEW_DEPENDENT) != 0) {
                        float gl = length(g);
                        float facing = gl > 1e-12 ? abs(dot(g, dir)) / gl : 0.0;
                        a0 *= P.viewDependent.x + P.viewDependent.y * pow(1.0 - facing, P.viewDependent.z);
                    }
                    float aStep = corrected ? a0
                                            : 1.0 - pow(1.0 - clamp(a0, 0.0, 1.0), w * invVoxel);
                    vec4 lit = shade(c, g, dir);
                    float wt = (1.0 - alpha) * aStep;
                    rgb += wt * lit.rgb;
                    alpha += wt;
                    if (alpha >= P.step.z) done = true;
                } else {  // labels
                    uint id = labelAt(s);
                    if (id == 0u || int(id) >= P.image.w) continue;
                    vec4 c = labelRgba[id];
                    if (!(c.a > 0.0)) continue;
                    if (!any) firstT = tm;
                    any = true;
                    float aStep = 1.0 - pow(1.0 - min(c.a, 1.0), w * invVoxel);
                    float wt = (1.0 - alpha) * aStep;
                    rgb += wt * c.rgb;
                    alpha += wt;
                    if (alpha >= P.step.z) done = true;
                }
            }
            r.samples += k - kFirst;
            if (!done) k = max(k, kLeafEnd);
            lastSlot = slot;
        }
        finalSlot = slot;
        if (done || exitAxis < 0 || tExit >= t1) break;
        bool forward = dv[exitAxis] > 0.0;
        int next = lbIndexNeighbour(at, 2 * exitAxis + (forward ? 1 : 0));
        if (next < 0) break;
        vec3 p = clamp(ov + dv * tExit, volLo, volHi);
        p[exitAxis] = forward ? hi[exitAxis] : lo[exitAxis];
        at = lbIndexDescend(next, p, dims, B, head);
        tCur = max(tCur, tExit);
    }

    if (mode == LB_MODE_DVR && corrected && !done && finalSlot >= 0 && h > 0.0) {
        // The cut last step, with the exact correction for its width.
        float ts = tBase + float(k) * h;
        float w = min(h, t1 - ts);
        BrickRef b = brickRef(finalSlot);
        vec3 s = texCoord(b, ov + dv * (ts + 0.5 * w));
        float f = realAt(s);
        vec4 c = sampleTf(f, rawRow);
        if (w > 0.0 && c.a > 0.0 && f >= P.opaqueRange.x && f <= P.opaqueRange.y) {
            ++r.samples;
            vec3 g = (kFlags & LB_FLAG_SHADED) != 0 ? worldGradient(b, s) : vec3(0.0);
            float aStep = 1.0 - pow(1.0 - clamp(c.a, 0.0, 1.0), w * invVoxel);
            vec4 lit = shade(c, g, dir);
            float wt = (1.0 - alpha) * aStep;
            rgb += wt * lit.rgb;
            alpha += wt;
        }
    }

    if (mode == LB_MODE_XRAY) {
        r.value = sum;
        r.color = vec4(vec3(sum), 1.0);
        r.hit = true;
    } else if (mode == LB_MODE_MIP) {
        r.value = best;
        r.depth = bestT;
        r.color = vec4(vec3(best), 1.0);
        r.hit = best > -kInf;
    } else if (mode == LB_MODE_ISO) {
        if (!isoFound && lastSlot >= 0) {
            // The reference's last sample sits on the exit point.
            BrickRef b = brickRef(lastSlot);
            if (realAt(texCoord(b, ov + dv * t1)) >= P.step.w) {
                isoBracketT = t1;
                isoBracketed = true;
                isoFound = true;
            }
        }
        if (isoBracketed) {
            // Bisection on the trilinear field between the bracketing samples.
            BrickRef b = brickRef(lastSlot);
            float ta = isoPrevT, tbb = isoBracketT;
            for (int it = 0; it < 24; ++it) {
                float mid = 0.5 * (ta + tbb);
                if (realAt(texCoord(b, ov + dv * mid)) >= P.step.w) tbb = mid;
                else ta = mid;
            }
            bestT = tbb;
        }
        if (isoFound) {
            BrickRef b = brickRef(lastSlot);
            vec3 s = texCoord(b, ov + dv * bestT);
            vec3 g = (kFlags & LB_FLAG_SHADED) != 0 ? worldGradient(b, s) : vec3(0.0);
            r.color = shade(vec4(P.isoColor.rgb, 1.0), g, dir);
            r.value = realAt(s);
            r.depth = bestT;
            r.hit = true;
        }
    } else {
        r.color = vec4(rgb, alpha);
        r.value = alpha;
        r.depth = firstT;
        r.hit = true;
    }
    return r;
}

Result traceLenticularSubpixel(int x, int y, int sub) {
    float dp = P.lenticular[0].x, pitch = P.lenticular[0].y, gap = P.lenticular[0].z;
    int views = int(P.lenticular[0].w);
    float dis = P.lenticular[1].x, slant = P.lenticular[1].y, offsetPx = P.lenticular[1].z;
    float W = P.lenticular[1].w, H = P.lenticular[2].x;
    // RayGeneration.cpp lenticularViewIndex / lenticularCameraX / lenticularRay.
    float xs = float(x) + (float(sub) + 0.5) / 3.0 - offsetPx - float(y) * slant;
    float lens = xs * dp / pitch;
    int view = clamp(int(floor((lens - floor(lens)) * float(views))), 0, views - 1);
    vec3 cam = vec3(-(float(view) - 0.5 * float(views - 1)) * dp * dis / gap, 0.0, dis);
    vec3 p = vec3((float(x) + (float(sub) + 0.5) / 3.0) * dp - 0.5 * W * dp,
                  0.5 * H * dp - (float(y) + 0.5) * dp, 0.0);
    return trace(cam, normalize(p - cam), 0.0);
}

// Each subgroup of n consecutive invocations renders a block of w x n/w pixels of the
// workgroup's tile, w = 2^floor(log2(n) / 2) (2x4 for llvmpipe's 8), not a row: its rays
// cross the same leaves and terminate together, so fewer lanes idle under the mask (about 10%
// less time on llvmpipe). Tiles go in a strided order (RaycastParams.tiles): llvmpipe gives
// each thread one contiguous run of workgroups, which would otherwise be one band of the image.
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
    uint n = uint(P.tiles.y * P.tiles.z);
    uint w = gl_WorkGroupID.y * uint(P.tiles.y) + gl_WorkGroupID.x;
    int tile = int((w * uint(P.tiles.x)) % n);
    return ivec2(tile % P.tiles.y, tile / P.tiles.y) * edge +
           ivec2((block % blocksPerRow) * width + lane % width,
                 (block / blocksPerRow) * height + lane / width);
}

void main() {
    ivec3 g = ivec3(pixelOfInvocation(), gl_GlobalInvocationID.z);
    gRealScale = lbPool.scalarDecode.x * lbPool.scalarDecode.z;
    gRealOffset = lbPool.scalarDecode.y * lbPool.scalarDecode.z + lbPool.scalarDecode.w;
    if (g.x >= P.image.x || g.y >= P.image.y || g.z >= P.image.z) return;
    Result r;
    if ((kFlags & LB_FLAG_LENTICULAR) != 0) {
        Result red = traceLenticularSubpixel(g.x, g.y, 0);
        r = traceLenticularSubpixel(g.x, g.y, 1);
        Result blue = traceLenticularSubpixel(g.x, g.y, 2);
        r.color = vec4(red.color.r, r.color.g, blue.color.b,
                       max(max(red.color.a, r.color.a), blue.color.a));
        r.samples += red.samples + blue.samples;
    } else {
        RayFrameGpu f = frames[g.z];
        vec2 u = vec2(g.xy) + 0.5;
        vec3 origin = f.o0.xyz + f.ox.xyz * u.x + f.oy.xyz * u.y;
        vec3 dir = normalize(f.d0.xyz + f.dx.xyz * u.x + f.dy.xyz * u.y);
        r = trace(origin, dir, f.o0.w);
    }
    int at = (g.z * P.image.y + g.y) * P.image.x + g.x;
    results[at].color = r.color;
    results[at].valueDepthHit = vec4(r.value, r.depth, r.hit ? 1.0 : 0.0, float(r.samples));
}
