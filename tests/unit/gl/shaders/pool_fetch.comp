#version 450 core
/// @brief Test shader: copies every sample of one pool slot out with texelFetch.
#include "brick_pool.glsl"

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(std430, binding = 1) writeonly buffer ScalarOut { float scalarOut[]; };
layout(std430, binding = 2) writeonly buffer GradientOut { vec4 gradientOut[]; };
layout(std430, binding = 3) writeonly buffer LabelOut { uint labelOut[]; };
uniform int slot;
uniform int channels;  // bit 0: gradient, bit 1: labels

void main() {
    int e = lbSlotEdge();
    ivec3 s = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(s, ivec3(e)))) return;
    int i = (s.z * e + s.y) * e + s.x;
    scalarOut[i] = lbFetchScalar(slot, s);
    if ((channels & 1) != 0) gradientOut[i] = lbFetchGradientTexel(slot, s);
    if ((channels & 2) != 0) labelOut[i] = lbFetchLabel(slot, s);
}
