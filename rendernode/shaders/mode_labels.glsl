/// @brief Labels: front-to-back compositing of the label colours, nearest label per sample
/// (ReferenceRenderer.cpp traceLabels).
#define LB_MODE_PAIRS 0
const bool kModeSkipsCells = true;
const bool kModeFullSteps = false;

struct ModeState {
    vec3 rgb;
    float alpha;
    float firstT;  // the first visible label's sample
    bool any;
    float invVoxel;
    float termination;  // uniforms read once per ray, not per sample
    int styles;
};

void modeBegin(out ModeState m, CastRay ray) {
    m.rgb = vec3(0.0);
    m.alpha = 0.0;
    m.firstT = 0.0;
    m.any = false;
    m.invVoxel = 1.0 / P.voxelMm;
    m.termination = P.earlyTermination;
    m.styles = P.labelStyleCount;
}

bool modeSkipsBrick(ModeState m, int slot) { return false; }
bool modeEnterBrick(inout ModeState m, BrickRef b, CastRay ray) { return false; }

// One exit (an inlined early return costs SIMD CPUs a flag and masks per sample).
bool modeSample(inout ModeState m, BrickRef b, CastRay ray, vec3 s, float tm, float w) {
    uint id = labelAt(s);
    if (id != 0u && int(id) < m.styles) {
        vec4 c = labelRgba[id];
        if (c.a > 0.0) {
            if (!m.any) m.firstT = tm;
            m.any = true;
            float aStep = 1.0 - pow(1.0 - min(c.a, 1.0), w * m.invVoxel);
            float wt = (1.0 - m.alpha) * aStep;
            m.rgb += wt * c.rgb;
            m.alpha += wt;
        }
    }
    return m.alpha >= m.termination;
}

Result modeEnd(ModeState m, CastRay ray, inout Walk w) {
    Result r;
    r.color = vec4(m.rgb, m.alpha);
    r.value = m.alpha;
    r.depth = m.firstT;
    r.hit = true;
    return r;
}
