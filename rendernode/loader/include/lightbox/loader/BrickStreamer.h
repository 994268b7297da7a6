/// @brief Decodes the bricks a working set misses on a pool of worker threads, in priority
/// order and off the render thread, holding a bounded number of decoded bricks for the GL side.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/loader/EmptySpaceCells.h"
#include "lightbox/loader/WorkingSetSelector.h"

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace lightbox::loader {

/// One decoded brick, ready for BrickPool::uploadChannel.
struct DecodedBrick {
    std::uint32_t node = 0;
    /// Decoded (B+2)^3 samples per channel (x fastest, the channel's element size), indexed
    /// by brick::Channel; empty for channels not requested or not stored.
    std::array<std::vector<std::byte>, brick::kChannelCount> channels;
    /// EmptySpaceCells' cellValueRanges of the scalar channel, when it was decoded while
    /// setCellRanges(true) was on.
    std::vector<float> cellRanges;
    /// EmptySpaceCells' cellLabelMasks of the label channel, under the same condition.
    std::vector<std::uint64_t> cellLabelMasks;
    /// The channels it was decoded for (the streamer's channels when it was requested).
    ChannelNeeds requested;
    /// Non-empty when a decode or checksum failed: one line naming the node and channel. The
    /// channels are then all empty; never upload such a brick.
    std::string error;
};

struct BrickStreamerOptions {
    int threads = 2;  ///< decode workers (at least 1)
    /// Most decoded bricks held at once, taken or not yet (decodes in flight count): bounds
    /// the streamer's memory to this many bricks. Workers wait while it is reached.
    std::size_t maxHeld = 64;
};

/// Counters for tests, logs and benchmarks; a snapshot taken under the streamer's lock.
struct BrickStreamerStats {
    std::size_t pending = 0;   ///< requested, not started
    std::size_t decoding = 0;  ///< in flight on a worker (for the current request or not)
    std::size_t ready = 0;     ///< decoded, not yet taken
    std::size_t peakHeld = 0;  ///< largest decoding + ready seen so far
    std::uint64_t decoded = 0;  ///< bricks decoded so far (errors included)
    std::uint64_t dropped = 0;  ///< decoded bricks discarded because no request wanted them
};

/// Decode queue between the loader and the GL thread. The render thread calls request() with
/// the nodes its residency table misses (first = most wanted) and take() to get decoded
/// bricks to upload; worker threads decode in between. Every public member is thread safe.
///
/// Semantics:
///  - request() replaces the queue of not-started requests. A node that is decoding or
///    decoded (not taken) for the same channels is not decoded again.
///  - take() hands out only nodes of the latest request, most wanted first among those
///    decoded. Decoded bricks the latest request no longer lists are discarded (they were
///    wanted by an earlier frame only), so stale work never fills the bounded queue.
///  - Workers start the most wanted pending node first; with one worker, bricks come out in
///    request order.
///  - A failed decode (bad checksum, corrupt zstd frame) yields a brick with `error` set;
///    nothing is thrown on a worker thread.
class BrickStreamer {
public:
    /// The store must outlive the streamer. Throws std::invalid_argument for threads < 1 or
    /// maxHeld < 1.
    BrickStreamer(const brick::BrickStoreReader& store, ChannelNeeds channels,
                  BrickStreamerOptions options = {});
    BrickStreamer(const brick::BrickStoreReader& store, ChannelNeeds channels, int threads);
    /// Drops what has not started, lets each worker finish its current brick, joins them.
    ~BrickStreamer();
    BrickStreamer(const BrickStreamer&) = delete;
    BrickStreamer& operator=(const BrickStreamer&) = delete;

    /// Replaces the queue by `nodes` (first = highest priority; repeats are ignored).
    /// Throws std::out_of_range, before changing anything, for a node the store lacks.
    void request(const std::vector<std::uint32_t>& nodes);
    /// Up to maxCount decoded bricks of the latest request, most wanted first; never blocks.
    std::vector<DecodedBrick> take(std::size_t maxCount);
    /// Waits until a brick can be taken or nothing is pending or decoding any more. Returns
    /// true when something can be taken.
    bool wait(std::chrono::milliseconds timeout);
    /// Waits until nothing is pending or decoding (the queue is drained or stalled on maxHeld
    /// with only decoded bricks left). Returns false on timeout.
    bool waitIdle(std::chrono::milliseconds timeout);
    /// Nodes of the latest request not yet taken: pending, decoding or decoded.
    std::size_t queued() const;
    /// Channels for later requests (a mode change). Everything not yet taken is dropped: the
    /// GL side rebuilds its pool for the new channels and requests again.
    void setChannels(ChannelNeeds channels);
    ChannelNeeds channels() const;
    /// Whether decodes from now on also compute the cell ranges and label masks (DVR, iso and
    /// labels skip empty cells with them; MIP and X-ray need none, and ranges cost a third of a
    /// scalar decode).
    void setCellRanges(bool on);
    BrickStreamerStats stats() const;

private:
    struct Job {
        std::uint32_t node = 0;
        std::uint64_t epoch = 0;  ///< channel epoch it was started under
    };

    void workerLoop();
    DecodedBrick decode(std::uint32_t node, const ChannelNeeds& needs, bool cellRanges) const;
    /// True when the latest request lists the node (under the lock).
    bool wanted(std::uint32_t node) const { return rank_.count(node) != 0; }
    bool idleLocked() const { return pending_.empty() && inFlight_.empty(); }
    bool canStartLocked() const;

    const brick::BrickStoreReader& store_;
    const std::size_t maxHeld_;

    mutable std::mutex mutex_;
    std::condition_variable workCv_;   // workers: a pending node and room to hold it
    std::condition_variable readyCv_;  // takers: a brick decoded or the queue drained
    bool stopping_ = false;
    ChannelNeeds channels_;
    bool cellRanges_ = false;
    std::uint64_t epoch_ = 0;  // bumped by setChannels: older decodes are never handed out
    std::deque<std::uint32_t> pending_;
    std::unordered_map<std::uint32_t, std::size_t> rank_;  // latest request: node -> position
    std::vector<Job> inFlight_;
    std::vector<DecodedBrick> ready_;
    std::size_t peakHeld_ = 0;
    std::uint64_t decodedCount_ = 0, droppedCount_ = 0;

    std::vector<std::thread> workers_;  // last: started once the state above exists
};

}  // namespace lightbox::loader
