/// @brief Iso-surface: the first crossing of the iso value, bisected on the trilinear field
/// between the bracketing samples, shaded (ReferenceRenderer.cpp traceIso).
#define LB_MODE_PAIRS 0
const bool kModeSkipsCells = true;
const bool kModeFullSteps = false;

struct ModeState {
    float prevT, prevF;  // the last sample below the iso value
    bool found;
    float bracketT;
    bool bracketed;      // false with found: the hit is the entry point itself
    float hitT;
    float iso;  // read once per ray, not per sample
};

void modeBegin(out ModeState m, CastRay ray) {
    m.prevT = ray.t0;
    m.prevF = 0.0;
    m.found = false;
    m.bracketT = 0.0;
    m.bracketed = false;
    m.hitT = ray.t0;
    m.iso = P.isoValue;
}

bool modeSkipsBrick(ModeState m, int slot) { return false; }

// The reference's first sample sits on the entry point.
bool modeEnterBrick(inout ModeState m, BrickRef b, CastRay ray) {
    m.prevT = ray.t0;
    m.prevF = realAt(texCoord(b, ray.ov + ray.dv * ray.t0));
    if (m.prevF >= P.isoValue) {
        m.found = true;
        m.hitT = ray.t0;
        return true;
    }
    return false;
}

// One exit (an inlined early return costs SIMD CPUs a flag and masks per sample).
bool modeSample(inout ModeState m, BrickRef b, CastRay ray, vec3 s, float tm, float w) {
    float f = realAt(s);
    bool hit = f >= m.iso;
    if (hit) {
        // Bracketed: the bisection runs once after the walk (a loop in here would run
        // masked on every sample of a SIMD CPU).
        m.bracketT = tm;
        m.bracketed = true;
        m.found = true;
    } else {
        m.prevT = tm;
        m.prevF = f;
    }
    return hit;
}

Result modeEnd(ModeState m, CastRay ray, inout Walk w) {
    Result r;
    r.color = vec4(0.0);
    r.value = 0.0;
    r.depth = 0.0;
    r.hit = false;
    if (!m.found && w.lastSlot >= 0) {
        // The reference's last sample sits on the exit point.
        BrickRef b = brickRef(w.lastSlot);
        if (realAt(texCoord(b, ray.ov + ray.dv * ray.t1)) >= P.isoValue) {
            m.bracketT = ray.t1;
            m.bracketed = true;
            m.found = true;
        }
    }
    if (m.bracketed) {
        // Bisection on the trilinear field between the bracketing samples.
        BrickRef b = brickRef(w.lastSlot);
        float ta = m.prevT, tb = m.bracketT;
        for (int it = 0; it < 24; ++it) {
            float mid = 0.5 * (ta + tb);
            if (realAt(texCoord(b, ray.ov + ray.dv * mid)) >= P.isoValue) tb = mid;
            else ta = mid;
        }
        m.hitT = tb;
    }
    if (m.found) {
        BrickRef b = brickRef(w.lastSlot);
        vec3 s = texCoord(b, ray.ov + ray.dv * m.hitT);
        vec3 g = (kFlags & LB_FLAG_SHADED) != 0 ? worldGradient(b, s) : vec3(0.0);
        r.color = shade(vec4(P.isoColor.rgb, 1.0), g, ray.dir);
        r.value = realAt(s);
        r.depth = m.hitT;
        r.hit = true;
    }
    return r;
}
