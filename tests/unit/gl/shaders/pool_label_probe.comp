#version 450 core
/// @brief Test shader: nearest-neighbour label ids of the pool at given brick sample coordinates.
#include "brick_pool.glsl"

layout(local_size_x = 64) in;
layout(std430, binding = 1) readonly buffer Probes { vec4 probes[]; };  // xyz: coordinate, w: slot
layout(std430, binding = 2) writeonly buffer Results { uint results[]; };
uniform int probeCount;

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= probeCount) return;
    results[i] = lbNearestLabel(int(probes[i].w), probes[i].xyz);
}
