/// @brief GLSL walk of the octree index (OctreeIndexLayout.h), mirroring loader::OctreeIndex.
// Coordinates are level-0 voxel coordinates: voxel centres at integers, the volume box from
// -0.5 to dims - 0.5.
#include "OctreeIndexLayout.h"

layout(binding = LB_OCTREE_INDEX_UNIT) uniform isamplerBuffer lbIndex;

ivec4 lbIndexTexel(int entry, int k) { return texelFetch(lbIndex, entry * LB_INDEX_TEXELS_PER_ENTRY + k); }

/// The box of the entry whose texel 0 is `head`: lo = brick * B 2^l - 0.5,
/// hi = min((brick + 1) B 2^l, dims) - 0.5.
void lbIndexBox(ivec4 head, ivec3 dims, int brickSize, out vec3 lo, out vec3 hi) {
    ivec3 b = ivec3(head.w, head.w >> 10, head.w >> 20) & 1023;
    int span = brickSize << head.z;
    lo = vec3(b * span) - 0.5;
    hi = vec3(min((b + 1) * span, dims)) - 0.5;
}

/// The leaf under `start` holding p, and its texel 0 in `head`; the upper child only where its
/// split lies in the volume.
int lbIndexDescend(int start, vec3 p, ivec3 dims, int brickSize, out ivec4 head) {
    int at = start;
    head = lbIndexTexel(at, 0);
    for (int guard = 0; guard < 32 && head.x >= 0; ++guard) {
        ivec3 b = ivec3(head.w, head.w >> 10, head.w >> 20) & 1023;
        ivec3 split = (2 * b + 1) * (brickSize << (head.z - 1));
        bvec3 upper = bvec3(split.x < dims.x && p.x >= float(split.x) - 0.5,
                            split.y < dims.y && p.y >= float(split.y) - 0.5,
                            split.z < dims.z && p.z >= float(split.z) - 0.5);
        at = head.x + (upper.x ? 1 : 0) + (upper.y ? 2 : 0) + (upper.z ? 4 : 0);
        head = lbIndexTexel(at, 0);
    }
    return at;
}

/// The neighbour across face 2 * axis + (forward ? 1 : 0).
int lbIndexNeighbour(int entry, int face) {
    ivec4 t = lbIndexTexel(entry, 2 + face / 4);
    int k = face % 4;
    return k == 0 ? t.x : (k == 1 ? t.y : (k == 2 ? t.z : t.w));
}
