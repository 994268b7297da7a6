/// @brief GLSL access to the brick pool: slot lookup, texel fetches and trilinear sampling.
// Coordinates inside a slot are brick sample coordinates: sample centres sit at integers,
// 0 is the first apron sample, 1 the brick's first voxel, B + 1 the last apron sample. Level
// voxel v of brick b is sample v - b * B + 1. Trilinear sampling stays inside the slot (and so
// is seamless across brick faces, thanks to the apron) for coordinates in [0, B + 1].
#include "BrickPoolLayout.h"

layout(std430, binding = LB_BRICK_POOL_BINDING) readonly buffer BrickPoolBlock {
    PoolHeader lbPool;
    BrickInfo lbBricks[];
};
layout(binding = LB_SCALAR_ATLAS_UNIT) uniform sampler3D lbScalarAtlas;
layout(binding = LB_GRADIENT_ATLAS_UNIT) uniform sampler3D lbGradientAtlas;
layout(binding = LB_LABEL_ATLAS_UNIT) uniform usampler3D lbLabelAtlas;
layout(std430, binding = LB_CELL_BOX_BINDING) readonly buffer CellBoxBlock {
    ivec4 lbCellBoxes[];  // per slot: octants 0-3, then 4-7 (LB_CELL_BOXES_PER_SLOT)
};

int lbSlotEdge() { return lbPool.atlasSize.w; }

float lbDecodeScalar(float texel) {
    return texel * lbPool.scalarDecode.x + lbPool.scalarDecode.y;
}

float lbRealValue(float stored) { return stored * lbPool.scalarDecode.z + lbPool.scalarDecode.w; }

/// Stored scalar of sample s of a slot.
float lbFetchScalar(int slot, ivec3 s) {
    return lbDecodeScalar(texelFetch(lbScalarAtlas, lbBricks[slot].atlasOrigin.xyz + s, 0).r);
}

/// Stored scalar at brick sample coordinate p, trilinear between the 8 nearest samples.
float lbSampleScalar(int slot, vec3 p) {
    vec3 t = (vec3(lbBricks[slot].atlasOrigin.xyz) + p + 0.5) / vec3(lbPool.atlasSize.xyz);
    return lbDecodeScalar(textureLod(lbScalarAtlas, t, 0.0).r);
}

/// The raw snorm8x4 gradient texel of sample s: xyz the unit direction along i, j, k, w the code.
vec4 lbFetchGradientTexel(int slot, ivec3 s) {
    return texelFetch(lbGradientAtlas, lbBricks[slot].atlasOrigin.xyz + s, 0);
}

/// Gradient magnitude in real units per mm from the w code (FORMAT.md): 2^((w - 64) / 4), 0 flat.
float lbGradientMagnitude(float wTexel) {
    float w = round(wTexel * 127.0);
    return w <= 0.0 ? 0.0 : exp2((w - 64.0) * 0.25);
}

/// Trilinearly filtered gradient texel at brick sample coordinate p.
vec4 lbSampleGradientTexel(int slot, vec3 p) {
    vec3 t = (vec3(lbBricks[slot].atlasOrigin.xyz) + p + 0.5) / vec3(lbPool.atlasSize.xyz);
    return textureLod(lbGradientAtlas, t, 0.0);
}

/// Label id of sample s (labels are never interpolated).
uint lbFetchLabel(int slot, ivec3 s) {
    return texelFetch(lbLabelAtlas, lbBricks[slot].atlasOrigin.xyz + s, 0).r;
}

/// Label id nearest to brick sample coordinate p.
uint lbNearestLabel(int slot, vec3 p) {
    return lbFetchLabel(slot, ivec3(floor(p + 0.5)));
}
