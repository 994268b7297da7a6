/// @brief `lightbox-node serve`: a render node of a lightbox-server cluster. Registers, takes
/// work orders (scene epochs and the images it owns), renders them on the GPU from a remote
/// brick store and streams the tiles back; heartbeats throughout; reconnects with backoff.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/cluster/Coordination.h"
#include "lightbox/raycast/ReferenceRenderer.h"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

namespace lightbox::node {

/// What a node needs from the cluster's transport; a fresh connection per (re)connect.
struct ClusterConnection {
    std::unique_ptr<cluster::CoordinatorClient> coordinator;
    /// Opens a dataset's store remotely (skeleton now, blobs on demand); thread safe blobs.
    std::function<std::unique_ptr<brick::BrickStoreReader>(const std::string& datasetId)> openStore;
};

struct ClusterNodeOptions {
    std::string name;
    std::uint64_t poolBudgetBytes = 1024ull << 20;
    int decodeThreads = 0;  ///< <= 0: all cores
    std::filesystem::path presetDir;
    /// Most time a frame waits for bricks beyond the pinned coarse levels; negative: the
    /// converged image, as the standalone CLI renders it.
    double frameLoadBudgetMs = -1;
    std::chrono::milliseconds initialBackoff{100}, maxBackoff{2000};
    /// Leave once this many epochs are rendered and the server has ended the stream (tests,
    /// the demo); 0: run until interrupted.
    int exitAfterEpochs = 0;
};

/// Counters of one node's run.
struct ClusterNodeStats {
    int connections = 0;       ///< successful registrations
    int epochsRendered = 0;
    int epochsSkipped = 0;     ///< superseded by a newer order before rendering
    std::uint64_t tilesSent = 0;
};

/// Runs until `interrupted` (or exitAfterEpochs), reconnecting through `connect` with
/// exponential backoff whenever the server is unreachable or the stream ends.
ClusterNodeStats runClusterNode(const ClusterNodeOptions& options,
                                const std::function<ClusterConnection()>& connect,
                                const std::atomic<bool>& interrupted);

/// A rendered image as a tile. Colour modes, and grey modes with a scene window, are mapped to
/// RGBA8 here exactly as the standalone writer maps them; grey modes without a window are sent
/// as Float32 values (NaN where the ray missed), because their window spans the whole frame.
cluster::RenderedTile toTile(const raycast::RenderedImage& image, display::RenderMode mode,
                             const std::optional<display::WindowLevel>& window);

}  // namespace lightbox::node
