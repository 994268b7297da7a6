/// @brief Streams a volume slab by slab into a brick-store octree, on all cores.
#pragma once

#include "lightbox/brick/BlobCodec.h"
#include "lightbox/brick/StoreMetadata.h"
#include "octree/SurfaceSource.h"
#include "volume/VolumeSource.h"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

namespace lightbox::octree {

struct BuildProgress {
    std::int64_t slicesRead = 0, slicesTotal = 0;
    std::int64_t bricksDone = 0, bricksTotal = 0;
    std::uint64_t bytesWritten = 0;
};

struct OctreeBuildOptions {
    int brickSize = 32;
    bool gradients = true;
    brick::BlobEncoding encoding;  ///< scalar and label channels
    /// Gradients are mostly noise that zstd barely shrinks (1.18:1 at level 1); its fastest level
    /// keeps 0.91x of that ratio at 6.7x the speed (docs/benchmarks/README.md).
    brick::BlobEncoding gradientEncoding{-5, false};
    /// Bound on the builder's working memory in bytes (0: no bound). Slabs in flight are
    /// reduced to fit; a volume whose minimal slab does not fit is refused.
    std::uint64_t memoryLimit = 0;
    int threads = 0;  ///< 0: all cores
    int histogramBins = 256;
    std::string createdBy = "lightbox-ingest";
    std::function<void(const BuildProgress&)> progress;
};

struct BuildSummary {
    brick::StoreMetadata metadata;
    std::int64_t bricks = 0, constantBlobs = 0;
    std::uint64_t sourceBytes = 0, storeBytes = 0;
    std::uint64_t estimatedWorkingMemory = 0;
};

/// Builds the octree of `source` (and `labels`, on the same grid, if given) into `store`,
/// written through a temporary file and renamed only when complete. `surfaces`, if given,
/// fills the surface channel (its levels must be the store's).
BuildSummary buildOctree(volume::VolumeSource& source, volume::LabelSource* labels,
                         const std::filesystem::path& store, const OctreeBuildOptions& options,
                         const SurfaceSource* surfaces = nullptr);

/// Working memory the builder needs for this volume with `rowsInFlight` brick rows per level.
std::uint64_t estimateWorkingMemory(const brick::Index3& dims, brick::ScalarType type,
                                    bool labels, int brickSize, int rowsInFlight, int threads);

}  // namespace lightbox::octree
