/// @brief Maximum intensity projection: the largest real value along the ray and where it
/// lies (ReferenceRenderer.cpp traceMip).
#define LB_MODE_PAIRS 0
const bool kModeSkipsCells = false;
const bool kModeFullSteps = false;

struct ModeState {
    float best, bestT;
};

void modeBegin(out ModeState m, CastRay ray) {
    m.best = -kInf;
    m.bestT = ray.t0;
}

// A brick whose maximum (apron included) cannot beat the best so far is skipped.
bool modeSkipsBrick(ModeState m, int slot) {
    return lbBricks[slot].range.y * lbPool.scalarDecode.z + lbPool.scalarDecode.w <= m.best;
}
bool modeEnterBrick(inout ModeState m, BrickRef b, CastRay ray) { return false; }

bool modeSample(inout ModeState m, BrickRef b, CastRay ray, vec3 s, float tm, float w) {
    float f = realAt(s);
    if (f > m.best) { m.best = f; m.bestT = tm; }
    return false;
}

Result modeEnd(ModeState m, CastRay ray, inout Walk w) {
    Result r;
    r.value = m.best;
    r.depth = m.bestT;
    r.color = vec4(vec3(m.best), 1.0);
    r.hit = m.best > -kInf;
    return r;
}
