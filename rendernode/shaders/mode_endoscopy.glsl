/// @brief Endoscopy's foreground (Neubauer et al. 2004, section 4.2): the first crossing of
/// the threshold along the ray, refined inside its cell to the crossing of the trilinear field,
/// shaded from the gradient, its distance along the ray as depth (ReferenceRenderer.cpp
/// traceEndoscopy). A tip inside tissue hits where the ray starts. Cells that cannot reach
/// the threshold are skipped by the leaf walk's visible-cell boxes.
#define LB_MODE_PAIRS 0
#define LB_MODE_MISS_DEPTH -1.0
const bool kModeSkipsCells = true;
const bool kModeFullSteps = false;

struct ModeState {
    float prevT;      // the last sample below the threshold
    bool found;
    float bracketT;   // the first sample at or above it
    bool bracketed;   // false with found: the hit is the entry point itself
    float hitT;
    float threshold;  // read once per ray, not per sample
};

void modeBegin(out ModeState m, CastRay ray) {
    m.prevT = ray.t0;
    m.found = false;
    m.bracketT = 0.0;
    m.bracketed = false;
    m.hitT = ray.t0;
    m.threshold = P.foregroundThreshold;
}

bool modeSkipsBrick(ModeState m, int slot) { return false; }

bool modeEnterBrick(inout ModeState m, BrickRef b, CastRay ray) {
    m.prevT = ray.t0;
    if (realAt(texCoord(b, ray.ov + ray.dv * ray.t0)) >= m.threshold) {
        m.found = true;
        m.hitT = ray.t0;
        return true;
    }
    return false;
}

// One exit (an inlined early return costs SIMD CPUs a flag and masks per sample).
bool modeSample(inout ModeState m, BrickRef b, CastRay ray, vec3 s, float tm, float w) {
    bool hit = realAt(s) >= m.threshold;
    if (hit) {
        m.bracketT = tm;
        m.bracketed = true;
        m.found = true;
    } else {
        m.prevT = tm;
    }
    return hit;
}

// The trilinear field at level-0 voxel p0 from the slot's eight nearest texels, in full float
// (a texture unit's filter weights may be coarser than the crossing needs).
float exactRealAt(BrickRef b, vec3 p0) {
    vec3 x = clamp(p0 * b.tScale + b.tOffset, b.tLo, b.tHi) * vec3(lbPool.atlasSize.xyz) - 0.5;
    ivec3 i = ivec3(floor(x));
    vec3 f = x - vec3(i);
    ivec3 hiTexel = ivec3(round(b.tHi * vec3(lbPool.atlasSize.xyz) - 0.5));
    ivec3 j = min(i + 1, hiTexel);
    float c000 = texelFetch(lbScalarAtlas, ivec3(i.x, i.y, i.z), 0).r;
    float c100 = texelFetch(lbScalarAtlas, ivec3(j.x, i.y, i.z), 0).r;
    float c010 = texelFetch(lbScalarAtlas, ivec3(i.x, j.y, i.z), 0).r;
    float c110 = texelFetch(lbScalarAtlas, ivec3(j.x, j.y, i.z), 0).r;
    float c001 = texelFetch(lbScalarAtlas, ivec3(i.x, i.y, j.z), 0).r;
    float c101 = texelFetch(lbScalarAtlas, ivec3(j.x, i.y, j.z), 0).r;
    float c011 = texelFetch(lbScalarAtlas, ivec3(i.x, j.y, j.z), 0).r;
    float c111 = texelFetch(lbScalarAtlas, ivec3(j.x, j.y, j.z), 0).r;
    float c00 = mix(c000, c100, f.x), c10 = mix(c010, c110, f.x);
    float c01 = mix(c001, c101, f.x), c11 = mix(c011, c111, f.x);
    float c = mix(mix(c00, c10, f.y), mix(c01, c11, f.y), f.z);
    return c * gRealScale + gRealOffset;
}

Result modeEnd(ModeState m, CastRay ray, inout Walk w) {
    Result r;
    r.color = vec4(0.0);
    r.value = 0.0;
    r.depth = -1.0;
    r.hit = false;
    if (!m.found && w.lastSlot >= 0) {
        // The last sample sits on the exit point.
        BrickRef b = brickRef(w.lastSlot);
        if (realAt(texCoord(b, ray.ov + ray.dv * ray.t1)) >= m.threshold) {
            m.bracketT = ray.t1;
            m.bracketed = true;
            m.found = true;
        }
    }
    if (m.bracketed) {
        // Bisection on the exact trilinear field between the bracketing samples (the
        // bracket's ends may fall in neighbouring cells: each evaluation finds its own).
        // 14 halvings of a half-voxel step leave 3e-5 voxel; 24 cost the tracheal view 1.2x
        // the CPU time for no change in depth against the exact reference.
        BrickRef b = brickRef(w.lastSlot);
        float ta = m.prevT, tb = m.bracketT;
        for (int it = 0; it < 14; ++it) {
            float mid = 0.5 * (ta + tb);
            if (exactRealAt(b, ray.ov + ray.dv * mid) >= m.threshold) tb = mid;
            else ta = mid;
        }
        m.hitT = tb;
    }
    if (m.found) {
        BrickRef b = brickRef(w.lastSlot);
        vec3 s = texCoord(b, ray.ov + ray.dv * m.hitT);
        vec3 g = (kFlags & LB_FLAG_SHADED) != 0 ? worldGradient(b, s) : vec3(0.0);
        r.color = shade(vec4(P.foregroundColor.rgb, 1.0), g, ray.dir);
        r.value = exactRealAt(b, ray.ov + ray.dv * m.hitT);
        r.depth = m.hitT;
        r.hit = true;
    }
    return r;
}
