/// @brief X-ray: the line integral of the real value, in real units x mm
/// (ReferenceRenderer.cpp traceXray).
#define LB_MODE_PAIRS 0
const bool kModeSkipsCells = false;
const bool kModeFullSteps = false;

struct ModeState {
    float sum;
};

void modeBegin(out ModeState m, CastRay ray) { m.sum = 0.0; }
bool modeSkipsBrick(ModeState m, int slot) { return false; }
bool modeEnterBrick(inout ModeState m, BrickRef b, CastRay ray) { return false; }

bool modeSample(inout ModeState m, BrickRef b, CastRay ray, vec3 s, float tm, float w) {
    m.sum += realAt(s) * w;
    return false;
}

Result modeEnd(ModeState m, CastRay ray, inout Walk w) {
    Result r;
    r.value = m.sum;
    r.depth = 0.0;
    r.color = vec4(vec3(m.sum), 1.0);
    r.hit = true;
    return r;
}
