/// @brief Brick streamer: a priority queue of decodes on std::thread workers, bounded output.
#include "lightbox/loader/BrickStreamer.h"

#include <algorithm>
#include <stdexcept>
#include <unordered_set>

namespace lightbox::loader {

using brick::Channel;

namespace {

const char* channelName(Channel c) {
    switch (c) {
        case Channel::Scalar: return "scalar";
        case Channel::Gradient: return "gradient";
        case Channel::Label: return "label";
        case Channel::Surface: return "surface";
    }
    return "unknown";
}

}  // namespace

BrickStreamer::BrickStreamer(const brick::BrickStoreReader& store, ChannelNeeds channels,
                             int threads)
    : BrickStreamer(store, channels, BrickStreamerOptions{threads}) {}

BrickStreamer::BrickStreamer(const brick::BrickStoreReader& store, ChannelNeeds channels,
                             BrickStreamerOptions options)
    : store_(store), maxHeld_(options.maxHeld), channels_(channels) {
    if (options.threads < 1)
        throw std::invalid_argument("BrickStreamer needs at least one decode thread");
    if (options.maxHeld < 1)
        throw std::invalid_argument("BrickStreamer must be allowed to hold at least one brick");
    workers_.reserve(static_cast<std::size_t>(options.threads));
    try {
        for (int i = 0; i < options.threads; ++i) workers_.emplace_back([this] { workerLoop(); });
    } catch (...) {
        // A thread that cannot be created leaves the ones already running to be joined here,
        // since the destructor of a half-built object never runs.
        {
            std::lock_guard lock(mutex_);
            stopping_ = true;
        }
        workCv_.notify_all();
        for (auto& w : workers_) w.join();
        throw;
    }
}

BrickStreamer::~BrickStreamer() {
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
        pending_.clear();
    }
    workCv_.notify_all();
    readyCv_.notify_all();
    for (auto& w : workers_) w.join();
}

bool BrickStreamer::canStartLocked() const {
    return !pending_.empty() && inFlight_.size() + ready_.size() < maxHeld_;
}

void BrickStreamer::request(const std::vector<std::uint32_t>& nodes) {
    const std::size_t count = store_.nodes().size();
    for (std::uint32_t n : nodes)
        if (n >= count)
            throw std::out_of_range("BrickStreamer::request: node " + std::to_string(n) +
                                    " is not in the store (" + std::to_string(count) +
                                    " nodes)");
    {
        std::lock_guard lock(mutex_);
        rank_.clear();
        rank_.reserve(nodes.size());
        for (std::uint32_t n : nodes) rank_.try_emplace(n, rank_.size());

        // Decoded bricks no request wants any more would only pin memory and be uploaded
        // for nothing.
        const auto stale = std::remove_if(ready_.begin(), ready_.end(),
                                          [&](const DecodedBrick& b) { return !wanted(b.node); });
        droppedCount_ += static_cast<std::uint64_t>(ready_.end() - stale);
        ready_.erase(stale, ready_.end());

        std::unordered_set<std::uint32_t> held;
        for (const auto& b : ready_) held.insert(b.node);
        for (const auto& j : inFlight_)
            if (j.epoch == epoch_) held.insert(j.node);
        pending_.clear();
        std::unordered_set<std::uint32_t> seen;
        for (std::uint32_t n : nodes)
            if (!held.count(n) && seen.insert(n).second) pending_.push_back(n);
    }
    workCv_.notify_all();
    readyCv_.notify_all();  // wait() returns if the new queue is empty
}

std::vector<DecodedBrick> BrickStreamer::take(std::size_t maxCount) {
    std::vector<DecodedBrick> out;
    {
        std::lock_guard lock(mutex_);
        const std::size_t n = std::min(maxCount, ready_.size());
        if (n == 0) return out;
        // Workers finish out of order; hand out the most wanted first.
        const auto byRank = [&](const DecodedBrick& a, const DecodedBrick& b) {
            return rank_.at(a.node) < rank_.at(b.node);
        };
        std::partial_sort(ready_.begin(), ready_.begin() + static_cast<std::ptrdiff_t>(n),
                          ready_.end(), byRank);
        out.reserve(n);
        for (std::size_t i = 0; i < n; ++i) out.push_back(std::move(ready_[i]));
        ready_.erase(ready_.begin(), ready_.begin() + static_cast<std::ptrdiff_t>(n));
    }
    workCv_.notify_all();  // room for more decodes
    return out;
}

bool BrickStreamer::wait(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    readyCv_.wait_for(lock, timeout,
                      [&] { return stopping_ || !ready_.empty() || idleLocked(); });
    return !ready_.empty();
}

bool BrickStreamer::waitIdle(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    // Stalled on maxHeld with nothing in flight counts as idle: only a take() can move on.
    return readyCv_.wait_for(lock, timeout, [&] {
        return stopping_ || idleLocked() || (inFlight_.empty() && !canStartLocked());
    });
}

std::size_t BrickStreamer::queued() const {
    std::lock_guard lock(mutex_);
    std::size_t n = pending_.size() + ready_.size();
    for (const auto& j : inFlight_) n += j.epoch == epoch_ && wanted(j.node);
    return n;
}

void BrickStreamer::setChannels(ChannelNeeds channels) {
    {
        std::lock_guard lock(mutex_);
        channels_ = channels;
        ++epoch_;
        droppedCount_ += ready_.size();
        ready_.clear();
        pending_.clear();
        rank_.clear();
    }
    workCv_.notify_all();
    readyCv_.notify_all();
}

ChannelNeeds BrickStreamer::channels() const {
    std::lock_guard lock(mutex_);
    return channels_;
}

BrickStreamerStats BrickStreamer::stats() const {
    std::lock_guard lock(mutex_);
    BrickStreamerStats s;
    s.pending = pending_.size();
    s.decoding = inFlight_.size();
    s.ready = ready_.size();
    s.peakHeld = peakHeld_;
    s.decoded = decodedCount_;
    s.dropped = droppedCount_;
    return s;
}

void BrickStreamer::workerLoop() {
    std::unique_lock lock(mutex_);
    for (;;) {
        workCv_.wait(lock, [&] { return stopping_ || canStartLocked(); });
        if (stopping_) return;
        const Job job{pending_.front(), epoch_};
        pending_.pop_front();
        inFlight_.push_back(job);
        peakHeld_ = std::max(peakHeld_, inFlight_.size() + ready_.size());
        const ChannelNeeds needs = channels_;
        const bool cellRanges = cellRanges_;

        lock.unlock();
        DecodedBrick brick = decode(job.node, needs, cellRanges);
        lock.lock();

        inFlight_.erase(std::find_if(inFlight_.begin(), inFlight_.end(), [&](const Job& j) {
            return j.node == job.node && j.epoch == job.epoch;
        }));
        ++decodedCount_;
        if (!stopping_ && job.epoch == epoch_ && wanted(job.node))
            ready_.push_back(std::move(brick));
        else
            ++droppedCount_;
        readyCv_.notify_all();
        // The slot this job held is free again: another worker may start (this one loops).
        workCv_.notify_one();
    }
}

void BrickStreamer::setCellRanges(bool on) {
    std::lock_guard lock(mutex_);
    cellRanges_ = on;
}

DecodedBrick BrickStreamer::decode(std::uint32_t node, const ChannelNeeds& needs,
                                   bool cellRanges) const {
    DecodedBrick b;
    b.node = node;
    b.requested = needs;
    const auto& record = store_.nodes()[node];
    for (int c = 0; c < brick::kChannelCount; ++c) {
        const auto ch = static_cast<Channel>(c);
        if (!needs.needs(ch) || record.channels[std::size_t(c)].codec == brick::Codec::Absent)
            continue;
        try {
            b.channels[std::size_t(c)] = store_.decode(node, ch);
        } catch (const std::exception& e) {
            b.error = "node " + std::to_string(node) + " " + channelName(ch) + ": " + e.what();
            for (auto& v : b.channels) std::vector<std::byte>().swap(v);
            break;
        }
    }
    const auto& scalar = b.channels[std::size_t(Channel::Scalar)];
    const auto& labels = b.channels[std::size_t(Channel::Label)];
    if (cellRanges && (!scalar.empty() || !labels.empty())) {
        const auto& m = store_.metadata();
        try {  // off the GL thread: the caster's empty-space cells come from these
            const CellLayout l = cellLayout(int(m.brickSize));
            if (!scalar.empty()) b.cellRanges = cellValueRanges(scalar, m.scalarType, l);
            if (!labels.empty()) b.cellLabelMasks = cellLabelMasks(labels, l);
        } catch (const std::exception& e) {
            b.error = "node " + std::to_string(node) + " empty-space cells: " + e.what();
            for (auto& v : b.channels) std::vector<std::byte>().swap(v);
        }
    }
    return b;
}

}  // namespace lightbox::loader
