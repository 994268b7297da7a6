#version 450 core
#extension GL_ARB_shader_ballot : require
/// @brief Test shader: each invocation of a 16x16 workgroup (the ray caster's) writes its
/// subgroup's size and its lane in it.
layout(local_size_x = 16, local_size_y = 16) in;
layout(std430, binding = 0) writeonly buffer Lanes { uvec2 lanes[]; };

void main() {
    lanes[gl_LocalInvocationIndex] = uvec2(gl_SubGroupSizeARB, gl_SubGroupInvocationARB);
}
