/// @brief The ray caster's device tuning in one place: what it is, and the choice per device
/// class (CPU rasterizer or GPU) from the GL capabilities. The image is the same for any.
#pragma once

#include "gl/HeadlessEglPlatform.h"

#include <string>
#include <vector>

namespace lightbox::gl {

/// Measured on llvmpipe (docs/benchmarks/render): every field is a compile-time define of
/// raycast.comp, so none costs a runtime branch. llvmpipe's threads per core are set before
/// the context exists (HeadlessEglOptions::softwareThreadsPerCore), so they are not here.
struct CasterTuning {
    /// Pixels per edge of the square tile one workgroup casts (LB_TILE_EDGE): 32 on CPU
    /// rasterizers (3-5% faster on llvmpipe than 16; 8 was 10% slower), 16 on GPUs, where a
    /// 1024-invocation group of this shader would be short of registers.
    int tileEdge = 16;
    /// Invocations per subgroup packed into one compact pixel block (LB_SIMD_LANES); 0: the
    /// driver's subgroup (GL_ARB_shader_ballot), 32 without it. 2x4 blocks of llvmpipe's 8
    /// lanes cross the same leaves and terminate together (8-10% less CPU time than rows).
    int simdLanes = 0;
    /// Workgroups visit tiles in a strided order (LB_STRIDED_TILES): llvmpipe hands each
    /// thread one contiguous run of workgroups, which would otherwise be one band of the image.
    bool stridedTiles = true;
    /// Unshaded, unmodulated DVR takes two samples per loop iteration (LB_PAIRED_SAMPLES): half
    /// the loop's overhead on SIMD CPUs, where every instruction of that loop counts.
    bool pairedSamples = true;

    /// The shader defines of this tuning ("LB_TILE_EDGE 32", ...).
    std::vector<std::string> defines() const;
};

/// The caster's tile edge for a device: `requested` when it is a power of 2 from 1 to 32 whose
/// square is at most `caps.maxComputeInvocations`; for 0, 32 on CPU rasterizers and 16 on
/// GPUs, halved until a workgroup holds its square. Throws GlError for any other value.
int casterTileEdge(const GlCapabilities& caps, int requested = 0);

/// The tuning for a device; `tileEdge` and `simdLanes` override the choice where non-zero
/// (tileEdge as casterTileEdge checks it; simdLanes < 0 counts as 0).
CasterTuning casterTuning(const GlCapabilities& caps, int tileEdge = 0, int simdLanes = 0);

}  // namespace lightbox::gl
