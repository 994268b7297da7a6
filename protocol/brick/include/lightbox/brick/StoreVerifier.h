/// @brief Full check of a brick store: every blob checksum, value ranges, aprons, octree links.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"

#include <functional>
#include <string>
#include <vector>

namespace lightbox::brick {

struct VerifyReport {
    std::size_t nodesChecked = 0;
    std::size_t blobsChecked = 0;
    std::vector<std::string> problems;  ///< one line each; empty when the store is sound
    bool ok() const { return problems.empty(); }
};

/// Decodes every blob (which checks its checksum), recomputes each brick's min/max and compares
/// every apron sample with the neighbour that owns it. The reader already checked the links.
VerifyReport verifyStore(const BrickStoreReader& reader,
                         const std::function<void(std::size_t done, std::size_t total)>& progress = {});

/// Decodes level `level` slab by slab: `sink(z0, count, voxels)` receives `count` z-slices of the
/// level (x fastest) in the channel's element type, for z0 = 0, B, 2B, ...
void decodeLevel(const BrickStoreReader& reader, int level, Channel channel,
                 const std::function<void(std::int64_t z0, std::int64_t count,
                                          std::span<const std::byte> voxels)>& sink);

}  // namespace lightbox::brick
