/// @brief Direct volume rendering: front-to-back compositing of the transfer function's
/// colours, opacity corrected per step, optional shading and opacity modulation
/// (ReferenceRenderer.cpp traceDvr).
// Unshaded, unmodulated DVR with the corrected table (tuning: LB_PAIRED_SAMPLES) takes two
// samples per loop iteration.
#if LB_PAIRED_SAMPLES && (LB_FLAGS & LB_FLAG_TF_CORRECTED) != 0 && (LB_FLAGS & (LB_FLAG_SHADED | LB_FLAG_BOUNDARY_ENHANCEMENT | LB_FLAG_VIEW_DEPENDENT)) == 0
#define LB_MODE_PAIRS 1
#else
#define LB_MODE_PAIRS 0
#endif

const bool kModeSkipsCells = true;
// Corrected table rows: alpha for a full step at each level, no pow per sample.
const bool kModeFullSteps = (kFlags & LB_FLAG_TF_CORRECTED) != 0;
// Unlit and unmodulated: no gradient is read at all.
const bool kDvrNeedsGradient =
    (kFlags & (LB_FLAG_SHADED | LB_FLAG_BOUNDARY_ENHANCEMENT | LB_FLAG_VIEW_DEPENDENT)) != 0;

struct ModeState {
    vec3 rgb;
    float alpha;
    float invVoxel;
    int rawRow;  // the table's row of the function itself
};

void modeBegin(out ModeState m, CastRay ray) {
    m.rgb = vec3(0.0);
    m.alpha = 0.0;
    m.invVoxel = 1.0 / P.voxelMm;
    m.rawRow = P.tfTableRows - 1;
}

bool modeSkipsBrick(ModeState m, int slot) { return false; }
bool modeEnterBrick(inout ModeState m, BrickRef b, CastRay ray) { return false; }

// Composites colour c with opacity aStep and gradient g.
void dvrComposite(inout ModeState m, vec4 c, float aStep, vec3 g, vec3 dir) {
    vec4 lit = shade(c, g, dir);
    float wt = (1.0 - m.alpha) * aStep;
    m.rgb += wt * lit.rgb;
    m.alpha += wt;
}

// One exit (an inlined early return costs SIMD CPUs a flag and masks per sample).
bool modeSample(inout ModeState m, BrickRef b, CastRay ray, vec3 s, float tm, float w) {
    float f = realAt(s);
    // (The corrected table is exactly 0 outside the opaque range already.)
    if (kModeFullSteps || (f >= P.opaqueLo && f <= P.opaqueHi)) {
        vec4 c = sampleTf(f, kModeFullSteps ? b.level : m.rawRow);
        if (c.a > 0.0) {
            vec3 g = kDvrNeedsGradient ? worldGradient(b, s) : vec3(0.0);
            float a0 = c.a;
            if ((kFlags & LB_FLAG_BOUNDARY_ENHANCEMENT) != 0) {
                float x = min(1.0, length(g) / P.boundaryGradientScale);
                a0 *= P.boundaryKc + P.boundaryKs * pow(x, P.boundaryKe);
            }
            if ((kFlags & LB_FLAG_VIEW_DEPENDENT) != 0) {
                float gl = length(g);
                float facing = gl > 1e-12 ? abs(dot(g, ray.dir)) / gl : 0.0;
                a0 *= P.viewKc + P.viewKs * pow(1.0 - facing, P.viewKe);
            }
            float aStep =
                kModeFullSteps ? a0 : 1.0 - pow(1.0 - clamp(a0, 0.0, 1.0), w * m.invVoxel);
            dvrComposite(m, c, aStep, g, ray.dir);
        }
    }
    return m.alpha >= P.earlyTermination;
}

#if LB_MODE_PAIRS
// Steps k.. of the leaf, two per iteration; the second adds nothing once the first reached
// the termination. Each sample's table texel comes straight from its atlas texel (the
// corrected table implies the table): fewer operations per sample.
void modeSamplePairs(inout ModeState m, BrickRef b, vec3 tRay0, vec3 tRayD, float tBase,
                     float h, inout int k, int kEnd, inout bool done) {
    float et = P.earlyTermination, ambient = P.ambient;  // unlit: shade() is c.rgb * ambient
    vec3 s0 = tRay0 + tRayD * (tBase + 0.5 * h), ds = tRayD * h;
    float tfScale = gRealScale * P.tfTableScale;
    float tfOffset = gRealOffset * P.tfTableScale + P.tfTableOffset;
    int tfRow = b.level * P.tfTableTexels;
    vec3 rgb = m.rgb;
    float alpha = m.alpha;
    // An odd last sample rides as a pair's second with weight 0 (its read may fall past the
    // slot, and is dropped): a loop for it alone would run (masked) once per leaf on SIMD CPUs.
    for (; k < kEnd && !done; k += 2) {
        vec3 sA = s0 + ds * float(k);
        vec4 cA = tfAtTexel(textureLod(lbScalarAtlas, sA, 0.0).r, tfScale, tfOffset, tfRow);
        vec4 cB = tfAtTexel(textureLod(lbScalarAtlas, sA + ds, 0.0).r, tfScale, tfOffset, tfRow);
        float wtA = (1.0 - alpha) * cA.a;
        rgb += (wtA * ambient) * cA.rgb;
        alpha += wtA;
        float wtB = alpha >= et || k + 1 >= kEnd ? 0.0 : (1.0 - alpha) * cB.a;
        rgb += (wtB * ambient) * cB.rgb;
        alpha += wtB;
        done = alpha >= et;
    }
    k = min(k, kEnd);
    m.rgb = rgb;
    m.alpha = alpha;
}
#endif

Result modeEnd(ModeState m, CastRay ray, inout Walk w) {
    if (kModeFullSteps && !w.done && w.finalSlot >= 0 && w.h > 0.0) {
        // The cut last step, with the exact correction for its width.
        float ts = w.tBase + float(w.k) * w.h;
        float wd = min(w.h, ray.t1 - ts);
        BrickRef b = brickRef(w.finalSlot);
        vec3 s = texCoord(b, ray.ov + ray.dv * (ts + 0.5 * wd));
        float f = realAt(s);
        vec4 c = sampleTf(f, m.rawRow);
        if (wd > 0.0 && c.a > 0.0 && f >= P.opaqueLo && f <= P.opaqueHi) {
            ++w.samples;
            vec3 g = (kFlags & LB_FLAG_SHADED) != 0 ? worldGradient(b, s) : vec3(0.0);
            float aStep = 1.0 - pow(1.0 - clamp(c.a, 0.0, 1.0), wd * m.invVoxel);
            dvrComposite(m, c, aStep, g, ray.dir);
        }
    }
    Result r;
    r.color = vec4(m.rgb, m.alpha);
    r.value = m.alpha;
    r.depth = 0.0;
    r.hit = true;
    return r;
}
