/// @brief The caster's tuning per device class.
#include "gl/CasterTuning.h"

#include "gl/GlError.h"

#include <algorithm>

namespace lightbox::gl {

namespace {
constexpr int kGpuTileEdge = 16;
constexpr int kCpuTileEdge = 32;
}  // namespace

std::vector<std::string> CasterTuning::defines() const {
    return {"LB_TILE_EDGE " + std::to_string(tileEdge),
            "LB_SIMD_LANES " + std::to_string(std::max(0, simdLanes)),
            std::string("LB_STRIDED_TILES ") + (stridedTiles ? "1" : "0"),
            std::string("LB_PAIRED_SAMPLES ") + (pairedSamples ? "1" : "0")};
}

int casterTileEdge(const GlCapabilities& caps, int requested) {
    if (requested == 0) {
        int edge = caps.cpuRasterizer() ? kCpuTileEdge : kGpuTileEdge;
        while (edge > 1 && caps.maxComputeInvocations > 0 &&
               edge * edge > caps.maxComputeInvocations)
            edge /= 2;
        return edge;
    }
    if (requested < 1 || requested > 32 || (requested & (requested - 1)) != 0 ||
        (caps.maxComputeInvocations > 0 && requested * requested > caps.maxComputeInvocations))
        throw GlError("caster tile edge " + std::to_string(requested) +
                      ": not a power of 2 from 1 to 32 whose square the driver allows (" +
                      std::to_string(caps.maxComputeInvocations) + " invocations)");
    return requested;
}

CasterTuning casterTuning(const GlCapabilities& caps, int tileEdge, int simdLanes) {
    CasterTuning t;
    t.tileEdge = casterTileEdge(caps, tileEdge);
    t.simdLanes = std::max(0, simdLanes);
    // Strided tiles and paired samples were measured on llvmpipe only; GPUs keep them (the
    // pairs halve a loop's overhead there too, and the tile order costs one multiply).
    t.stridedTiles = true;
    t.pairedSamples = true;
    return t;
}

}  // namespace lightbox::gl
