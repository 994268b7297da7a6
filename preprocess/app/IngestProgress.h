/// @brief Progress of an ingest: a bar on a terminal, JSON lines for the server to relay.
#pragma once

#include "octree/OctreeBuilder.h"

#include <chrono>
#include <string>

namespace lightbox::ingest {

enum class ProgressStyle { Auto, Bar, Json, None };

class IngestProgress {
public:
    explicit IngestProgress(ProgressStyle style);
    /// A named stage such as "scan", "retrieve", "build"; done/total in its own units.
    void stage(const std::string& name, std::int64_t done, std::int64_t total);
    void build(const octree::BuildProgress& p);
    void finish(const std::string& json);

private:
    ProgressStyle style_;
    std::chrono::steady_clock::time_point last_{};
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace lightbox::ingest
