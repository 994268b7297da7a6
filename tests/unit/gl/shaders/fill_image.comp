#version 450 core
/// @brief Test shader: fills two images with functions the test recomputes on the CPU.
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, r32ui) uniform writeonly uimage2D hashImage;
layout(binding = 1, r32f) uniform writeonly image2D waveImage;
uniform uint seed;

// An integer hash (exact on any GPU), so every texel of the readback can be checked exactly.
uint hash32(uint x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, imageSize(hashImage)))) return;
    imageStore(hashImage, p, uvec4(hash32(uint(p.x) + uint(p.y) * 65536u + seed)));
    imageStore(waveImage, p, vec4(sin(0.1 * float(p.x)) * cos(0.07 * float(p.y))));
}
