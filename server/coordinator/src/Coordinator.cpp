/// @brief Coordinator: registry, epochs, assignment and rebalancing, frame assembly, failover.
#include "lightbox/coordinator/Coordinator.h"
#include "lightbox/coordinator/Assignment.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <random>
#include <stdexcept>

namespace lightbox::coordinator {

using cluster::TransportError;

namespace {

std::string makeSalt() {
    std::random_device rd;
    char buf[16];
    std::snprintf(buf, sizeof buf, "%08x", static_cast<unsigned>(rd()));
    return buf;
}

long long msSince(std::chrono::steady_clock::time_point t, std::chrono::steady_clock::time_point now) {
    return std::chrono::duration_cast<std::chrono::milliseconds>(now - t).count();
}

}  // namespace

std::string_view nodeStateName(NodeState s) {
    switch (s) {
    case NodeState::Joining: return "joining";
    case NodeState::Active: return "active";
    case NodeState::Draining: return "draining";
    case NodeState::Dead: return "dead";
    }
    return "unknown";
}

CoordinatorOptions CoordinatorOptions::from(const ClusterConfig& c) {
    CoordinatorOptions o;
    o.heartbeatInterval = c.heartbeatInterval;
    o.deadAfter = c.deadAfter;
    o.stallAfter = c.stallAfter;
    o.expectedNodes = c.expectedNodes;
    o.maxPendingEpochs = c.maxPendingEpochs;
    o.rebalance = c.rebalance;
    return o;
}

Coordinator::Coordinator(CoordinatorOptions options, FrameConsumer consumer)
    : options_(std::move(options)), consumer_(std::move(consumer)), salt_(makeSalt()) {
    if (options_.deadAfter.count() <= 0 || options_.heartbeatInterval.count() <= 0)
        throw std::invalid_argument("coordinator: heartbeat interval and deadline must be positive");
    if (options_.maxPendingEpochs < 1 || options_.expectedNodes < 1)
        throw std::invalid_argument("coordinator: expectedNodes and maxPendingEpochs must be >= 1");
    monitor_ = std::thread([this] { monitorLoop(); });
    delivery_ = std::thread([this] { deliveryLoop(); });
}

Coordinator::~Coordinator() { shutdown(); }

void Coordinator::shutdown() {
    {
        std::lock_guard lk(mu_);
        if (!stopping_) {
            stopping_ = true;
            for (auto& [id, n] : nodes_) queueClose(n);
        }
    }
    monitorCv_.notify_all();
    deliverCv_.notify_all();
    changed_.notify_all();
    for (std::thread* t : {&monitor_, &delivery_}) {
        if (!t->joinable()) continue;
        // A consumer that shuts the coordinator down runs on the delivery thread itself.
        if (t->get_id() == std::this_thread::get_id())
            t->detach();
        else
            t->join();
    }
    flushOrders();
}

// ---------------------------------------------------------------- registry (mu_ held)

Coordinator::Node* Coordinator::find(const std::string& id) {
    auto it = nodes_.find(id);
    return it == nodes_.end() ? nullptr : &it->second;
}

std::vector<Coordinator::Node*> Coordinator::activeNodes() {
    std::vector<Node*> out;
    for (auto& [id, n] : nodes_)
        if (n.state == NodeState::Active && n.sink && !n.closeQueued) out.push_back(&n);
    std::sort(out.begin(), out.end(), [](const Node* a, const Node* b) { return a->seq < b->seq; });
    return out;
}

double Coordinator::tileMsOf(const Node& n) const {
    if (n.samples > 0) return n.measuredMs;
    return n.lastBeat.meanTileMs > 0 ? n.lastBeat.meanTileMs : 0;
}

int Coordinator::outstanding(const std::string& id) const {
    int count = 0;
    for (const auto& [epoch, p] : pending_)
        for (std::size_t i = 0; i < p.owner.size(); ++i)
            if (!p.have[i] && p.owner[i] == id) ++count;
    return count;
}

void Coordinator::queueClose(Node& n, bool rejoin) {
    if (!n.sink || n.closeQueued) return;
    outbox_.push_back(Outgoing{n.id, n.sink, {}, true, rejoin});
    n.closeQueued = true;
}

void Coordinator::closeDrained() {
    for (auto& [id, n] : nodes_)
        if (n.state == NodeState::Draining && n.sink && !n.closeQueued && outstanding(id) == 0)
            queueClose(n);
}

// ---------------------------------------------------------------- assignment (mu_ held)

namespace {

/// Speeds (tiles per ms) for planning: measured nodes by their time, the others at the mean
/// measured speed; all equal when nothing is measured yet.
std::vector<double> planningWeights(const std::vector<double>& ms, const std::vector<bool>& known) {
    double sum = 0;
    int count = 0;
    for (std::size_t i = 0; i < ms.size(); ++i)
        if (known[i]) {
            sum += 1.0 / ms[i];
            ++count;
        }
    const double fallback = count ? sum / count : 1.0;
    std::vector<double> w(ms.size());
    for (std::size_t i = 0; i < ms.size(); ++i) w[i] = known[i] ? 1.0 / ms[i] : fallback;
    return w;
}

}  // namespace

std::vector<int> Coordinator::planCounts(const std::vector<Node*>& nodes, int images) {
    const std::size_t n = nodes.size();
    std::vector<std::string> ids(n);
    std::vector<double> ms(n);
    std::vector<bool> known(n);
    bool allKnown = true;
    for (std::size_t i = 0; i < n; ++i) {
        ids[i] = nodes[i]->id;
        ms[i] = nodes[i]->measuredMs;
        known[i] = nodes[i]->samples >= options_.rebalance.minSamples && ms[i] > 0;
        allKnown = allKnown && known[i];
    }
    if (options_.rebalance.policy == RebalancePolicy::Static) {
        plan_ = Plan{ids, splitProportional(images, std::vector<double>(n, 1.0)), images};
        return plan_.counts;
    }
    if (ids == plan_.ids && images == plan_.images) {
        // Same nodes, same display: move only for a clear gain, so that timing noise does not
        // shuffle ranges (and the bricks each node holds) from one epoch to the next.
        if (allKnown) {
            auto candidate = splitProportional(images, planningWeights(ms, known));
            if (predictedFrameMs(candidate, ms) <
                (1.0 - options_.rebalance.hysteresis) * predictedFrameMs(plan_.counts, ms))
                plan_.counts = std::move(candidate);
        }
        return plan_.counts;
    }
    plan_ = Plan{ids, splitProportional(images, planningWeights(ms, known)), images};
    return plan_.counts;
}

void Coordinator::sendImages(std::uint64_t epoch, Pending& p, const std::vector<int>& images,
                             const std::vector<Node*>& nodes, const std::vector<int>& counts) {
    const auto runs = contiguousRanges(images, counts);
    const auto now = Clock::now();
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        if (runs[i].empty()) continue;
        Node& n = *nodes[i];
        // A node that held nothing starts its stall clock now, not at its last tile.
        if (outstanding(n.id) == 0) n.lastProgress = now;
        for (int image : runs[i]) p.owner[image] = n.id;
        outbox_.push_back(Outgoing{n.id, n.sink, cluster::WorkOrder{p.scene, runs[i]}, false});
    }
}

void Coordinator::dispatch(std::uint64_t epoch, Pending& p) {
    p.dispatched = true;
    const auto nodes = activeNodes();
    if (nodes.empty()) return;  // orphans until a node opens its stream
    const int images = static_cast<int>(p.owner.size());
    std::vector<int> all(images);
    std::iota(all.begin(), all.end(), 0);
    sendImages(epoch, p, all, nodes, planCounts(nodes, images));
}

void Coordinator::assignOrphans() {
    if (!started_ || pending_.empty()) return;
    // Only the newest epoch is worth finishing; older ones holding orphans cannot complete.
    const std::uint64_t newestEpoch = pending_.rbegin()->first;
    for (auto it = pending_.begin(); it != pending_.end() && it->first != newestEpoch;) {
        const Pending& p = it->second;
        bool orphaned = false;
        for (std::size_t i = 0; i < p.owner.size() && !orphaned; ++i)
            orphaned = !p.have[i] && p.owner[i].empty();
        if (orphaned)
            abandon(it++);
        else
            ++it;
    }
    Pending& p = pending_.rbegin()->second;
    if (!p.dispatched) return;
    std::vector<int> orphans;
    for (std::size_t i = 0; i < p.owner.size(); ++i)
        if (!p.have[i] && p.owner[i].empty()) orphans.push_back(static_cast<int>(i));
    const auto nodes = activeNodes();
    if (orphans.empty() || nodes.empty()) return;
    std::vector<double> ms(nodes.size());
    std::vector<bool> known(nodes.size());
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        ms[i] = nodes[i]->measuredMs;
        known[i] = nodes[i]->samples >= options_.rebalance.minSamples && ms[i] > 0;
    }
    const auto weights = options_.rebalance.policy == RebalancePolicy::Static
                             ? std::vector<double>(nodes.size(), 1.0)
                             : planningWeights(ms, known);
    sendImages(newestEpoch, p, orphans, nodes,
               splitProportional(static_cast<int>(orphans.size()), weights));
    ++stats_.reassignments;
    stats_.reassignedImages += orphans.size();
}

void Coordinator::tryStart() {
    if (started_ || static_cast<int>(activeNodes().size()) < options_.expectedNodes) return;
    started_ = true;
    if (pending_.empty()) return;
    // Epochs submitted while the cluster assembled: only the newest is still wanted.
    while (pending_.size() > 1) abandon(pending_.begin());
    dispatch(pending_.begin()->first, pending_.begin()->second);
}

void Coordinator::abandon(std::map<std::uint64_t, Pending>::iterator it) {
    ++stats_.epochsAbandoned;
    pending_.erase(it);
}

void Coordinator::complete(std::uint64_t epoch) {
    auto it = pending_.find(epoch);
    Pending& p = it->second;
    auto frame = std::make_shared<Frame>();
    frame->epoch = epoch;
    frame->scene = std::move(p.scene);
    frame->display = std::move(p.display);
    frame->tiles = std::move(p.tiles);
    frame->submittedAt = p.submittedAt;
    frame->completedAt = Clock::now();
    lastFrame_ = frame;
    lastComplete_ = epoch;
    // Tile times fold into each node's running mean once per epoch: per tile, the mean would
    // follow whichever images (dense or empty views) came last in the node's range.
    const double a = options_.rebalance.smoothing;
    for (auto& [id, n] : nodes_) {
        if (n.epochTiles == 0) continue;
        const double mean = n.epochSumMs / n.epochTiles;
        n.measuredMs = n.samples == 0 ? mean : (1 - a) * n.measuredMs + a * mean;
        n.samples += n.epochTiles;
        n.epochSumMs = 0;
        n.epochTiles = 0;
    }
    ++stats_.epochsCompleted;
    pending_.erase(it);
    // Older incomplete epochs would now arrive out of order: drop them (Agus et al. 2008 Fig. 6).
    while (!pending_.empty() && pending_.begin()->first < epoch) abandon(pending_.begin());
    if (consumer_) {
        // A consumer that falls behind gets the newest frames, not an ever longer queue of
        // 30 MB light fields it would show too late anyway.
        while (static_cast<int>(deliveries_.size()) >= options_.maxPendingEpochs) {
            deliveries_.pop_front();
            ++stats_.framesSkipped;
        }
        deliveries_.push_back(std::move(frame));
        deliverCv_.notify_one();
    }
    changed_.notify_all();
}

void Coordinator::markDead(Node& n, const std::string& reason) {
    if (n.state == NodeState::Dead) return;
    n.state = NodeState::Dead;
    n.reason = reason;
    n.diedAt = Clock::now();
    ++stats_.nodesDied;
    spdlog::log(reason == "drained" ? spdlog::level::info : spdlog::level::warn,
                "coordinator: node {} ({}) is dead: {}", n.id, n.caps.name, reason);
    // Silent past a deadline is not leaving: a node that was only stalled registers again.
    queueClose(n, reason != "drained" && reason != "removed" &&
                      reason != "replaced by a new registration");
    for (auto& [epoch, p] : pending_)
        for (std::size_t i = 0; i < p.owner.size(); ++i)
            if (!p.have[i] && p.owner[i] == n.id) p.owner[i].clear();
    assignOrphans();
    closeDrained();
    changed_.notify_all();
}

void Coordinator::pruneDead(Clock::time_point now) {
    std::vector<std::pair<Clock::time_point, std::string>> dead;
    for (const auto& [id, n] : nodes_)
        if (n.state == NodeState::Dead) dead.emplace_back(n.diedAt, id);
    std::sort(dead.begin(), dead.end());
    const std::size_t cap = static_cast<std::size_t>(std::max(0, options_.maxDeadRows));
    for (std::size_t i = 0; i < dead.size(); ++i) {
        if (dead.size() - i <= cap && now - dead[i].first < options_.deadRowLifetime) break;
        nodes_.erase(dead[i].second);
        ++stats_.deadRowsPruned;
    }
}

// ---------------------------------------------------------------- CoordinatorService

cluster::Registration Coordinator::registerNode(const cluster::NodeCapabilities& caps,
                                                const cluster::Caller& caller) {
    cluster::Registration reg{{}, options_.heartbeatInterval};
    {
        std::lock_guard lk(mu_);
        if (stopping_) throw TransportError("coordinator is shutting down");
        // The node's earlier rows: a flapping node keeps one row, not one per flap.
        std::vector<std::string> replaced;
        for (const auto& [id, n] : nodes_) {
            if (n.caller.principal != caller.principal || n.caps.name != caps.name) continue;
            if (n.state == NodeState::Dead || !caller.principal.empty()) replaced.push_back(id);
        }
        for (const auto& id : replaced) {
            markDead(nodes_.at(id), "replaced by a new registration");
            nodes_.erase(id);
            ++stats_.deadRowsPruned;
        }
        const std::uint64_t seq = nextSeq_++;
        Node n;
        n.id = "node-" + std::to_string(seq) + "-" + salt_;
        n.seq = seq;
        n.caps = caps;
        n.caller = caller;
        n.lastHeartbeat = n.lastProgress = Clock::now();
        spdlog::info("coordinator: node {} registered ({}, {})", n.id, caps.name, caps.glRenderer);
        reg.nodeId = n.id;
        nodes_.emplace(reg.nodeId, std::move(n));
        pruneDead(Clock::now());
    }
    flushOrders();  // the close of a replaced living row
    return reg;
}

void Coordinator::requireOwner(const Node& n, const cluster::Caller& caller) const {
    if (n.caller.principal != caller.principal || n.caller.connection != caller.connection)
        throw cluster::ForeignNodeError("node id " + n.id +
                                        " belongs to another credential or connection");
}

void Coordinator::workStreamOpened(const std::string& nodeId,
                                   std::shared_ptr<cluster::WorkOrderSink> sink,
                                   const cluster::Caller& caller) {
    {
        std::unique_lock lk(mu_);
        Node* n = find(nodeId);
        if (!n || n->state == NodeState::Dead || stopping_) {
            lk.unlock();
            if (sink) sink->close();
            throw TransportError("unknown or dead node id " + nodeId + ": register again");
        }
        try {
            requireOwner(*n, caller);
        } catch (const cluster::ForeignNodeError&) {
            lk.unlock();
            if (sink) sink->close();
            throw;
        }
        const bool reopened = n->sink != nullptr;
        if (reopened && n->sink != sink && !n->closeQueued) queueClose(*n);
        n->sink = std::move(sink);
        n->closeQueued = false;
        n->lastHeartbeat = Clock::now();
        if (n->state == NodeState::Joining) n->state = NodeState::Active;
        if (reopened) {
            // Orders queued on the old stream may be lost: send what it still owes again.
            for (auto& [epoch, p] : pending_) {
                std::vector<int> owed;
                for (std::size_t i = 0; i < p.owner.size(); ++i)
                    if (!p.have[i] && p.owner[i] == nodeId) owed.push_back(static_cast<int>(i));
                if (!owed.empty())
                    outbox_.push_back(Outgoing{nodeId, n->sink, {p.scene, owed}, false});
            }
        }
        tryStart();
        assignOrphans();
        closeDrained();
        changed_.notify_all();
    }
    flushOrders();
}

void Coordinator::workStreamClosed(const std::string& nodeId) {
    {
        std::lock_guard lk(mu_);
        Node* n = find(nodeId);
        if (!n || n->state == NodeState::Dead) return;
        n->sink.reset();  // already closed: nothing to close
        const bool drained = n->state == NodeState::Draining && outstanding(nodeId) == 0;
        markDead(*n, drained ? "drained" : "work stream closed");
        pruneDead(Clock::now());
    }
    flushOrders();
}

void Coordinator::heartbeat(const cluster::Heartbeat& beat, const cluster::Caller& caller) {
    std::lock_guard lk(mu_);
    Node* n = find(beat.nodeId);
    if (!n || n->state == NodeState::Dead)
        throw TransportError("unknown or dead node id " + beat.nodeId + ": register again");
    requireOwner(*n, caller);
    n->lastHeartbeat = Clock::now();
    n->lastBeat = beat;
}

void Coordinator::tileReceived(cluster::RenderedTile tile, const cluster::Caller& caller) {
    {
        std::lock_guard lk(mu_);
        ++stats_.tilesReceived;
        Node* sender = find(tile.nodeId);
        if (sender && (sender->caller.principal != caller.principal ||
                       sender->caller.connection != caller.connection)) {
            ++stats_.droppedForeign;
            ++stats_.tilesDropped;
            requireOwner(*sender, caller);
        }
        // Any tile shows the node is rendering, even one of an epoch abandoned meanwhile: it
        // is working through its queue, not hung.
        if (sender && sender->state != NodeState::Dead) sender->lastProgress = Clock::now();
        auto drop = [&](std::uint64_t& counter) {
            ++counter;
            ++stats_.tilesDropped;
        };
        auto it = pending_.find(tile.epoch);
        if (it == pending_.end()) return drop(stats_.droppedStale);
        Pending& p = it->second;
        const int images = static_cast<int>(p.owner.size());
        if (tile.image < 0 || tile.image >= images || p.owner[tile.image] != tile.nodeId)
            return drop(stats_.droppedUnassigned);
        const int w = p.display->imageWidth(), h = p.display->imageHeight();
        // Both pixel formats are 4 bytes per pixel (RGBA8, float32).
        if (tile.width != w || tile.height != h ||
            tile.pixels.size() != static_cast<std::size_t>(w) * h * 4)
            return drop(stats_.droppedBadSize);
        if (p.have[tile.image]) return drop(stats_.droppedDuplicate);
        if (Node* n = sender) {
            if (tile.renderMs > 0 && p.measured) {
                n->epochSumMs += tile.renderMs;
                ++n->epochTiles;
            }
            ++n->tilesAccepted;
        }
        const int image = tile.image;
        p.tiles[image] = std::move(tile);
        p.have[image] = true;
        if (++p.received == images) complete(it->first);
        closeDrained();
    }
    flushOrders();
}

// ---------------------------------------------------------------- server side

std::uint64_t Coordinator::submit(std::string datasetId, std::string displayJson,
                                  std::string sceneJson, bool measured) {
    std::shared_ptr<const display::DisplayModel> model;
    {
        std::lock_guard lk(mu_);
        if (stopping_) throw std::logic_error("coordinator is shut down");
        if (const auto it = displays_.find(displayJson); it != displays_.end()) model = it->second;
    }
    if (!model) {
        // Parsed outside the lock: a 96-projector description takes a moment.
        auto parsed = std::make_shared<display::DisplayModel>(
            display::parseDisplayText(displayJson, "submitted display"));
        if (parsed->imageCount() <= 0) throw display::ConfigError("submitted display: no images");
        model = std::move(parsed);
    }
    std::uint64_t epoch;
    {
        std::lock_guard lk(mu_);
        if (displays_.size() >= 4 && !displays_.count(displayJson)) displays_.clear();
        displays_[displayJson] = model;
        epoch = nextEpoch_++;
        const auto images = static_cast<std::size_t>(model->imageCount());
        Pending p;
        p.scene = cluster::SceneEpoch{epoch, std::move(datasetId), std::move(displayJson),
                                      std::move(sceneJson)};
        p.display = model;
        p.measured = measured;
        p.submittedAt = Clock::now();
        p.owner.assign(images, std::string());
        p.tiles.resize(images);
        p.have.assign(images, false);
        ++stats_.epochsSubmitted;
        Pending& ref = pending_.emplace(epoch, std::move(p)).first->second;
        if (started_)
            dispatch(epoch, ref);
        else
            tryStart();
        while (static_cast<int>(pending_.size()) > options_.maxPendingEpochs)
            abandon(pending_.begin());
        closeDrained();
    }
    flushOrders();
    return epoch;
}

void Coordinator::startNow() {
    {
        std::lock_guard lk(mu_);
        if (started_) return;
        started_ = true;
        while (pending_.size() > 1) abandon(pending_.begin());
        if (!pending_.empty()) dispatch(pending_.begin()->first, pending_.begin()->second);
    }
    flushOrders();
}

void Coordinator::drain(const std::string& nodeId) {
    {
        std::lock_guard lk(mu_);
        Node* n = find(nodeId);
        if (!n) throw std::invalid_argument("unknown node id " + nodeId);
        if (n->state == NodeState::Dead) return;
        n->state = NodeState::Draining;
        closeDrained();
    }
    flushOrders();
}

void Coordinator::remove(const std::string& nodeId) {
    {
        std::lock_guard lk(mu_);
        Node* n = find(nodeId);
        if (!n) throw std::invalid_argument("unknown node id " + nodeId);
        markDead(*n, "removed");
        nodes_.erase(nodeId);
    }
    flushOrders();
}

std::shared_ptr<const Frame> Coordinator::lastCompleteFrame() const {
    std::lock_guard lk(mu_);
    return lastFrame_;
}

std::shared_ptr<const Frame> Coordinator::waitForFrame(std::uint64_t minEpoch,
                                                       std::chrono::milliseconds timeout) const {
    std::unique_lock lk(mu_);
    changed_.wait_for(lk, timeout, [&] { return lastComplete_ >= minEpoch || stopping_; });
    return lastComplete_ >= minEpoch ? lastFrame_ : nullptr;
}

bool Coordinator::waitForActiveNodes(int count, std::chrono::milliseconds timeout) const {
    std::unique_lock lk(mu_);
    auto active = [&] {
        int c = 0;
        for (const auto& [id, n] : nodes_)
            if (n.state == NodeState::Active && n.sink && !n.closeQueued) ++c;
        return c;
    };
    return changed_.wait_for(lk, timeout, [&] { return stopping_ || active() >= count; }) &&
           active() >= count;
}

std::vector<NodeRow> Coordinator::nodeTable() const {
    std::lock_guard lk(mu_);
    const auto now = Clock::now();
    // Assignment shown: the newest dispatched epoch's, else who rendered the last frame.
    const Pending* newest = nullptr;
    for (auto it = pending_.rbegin(); it != pending_.rend() && !newest; ++it)
        if (it->second.dispatched) newest = &it->second;
    std::vector<const Node*> order;
    for (const auto& [id, n] : nodes_) order.push_back(&n);
    std::sort(order.begin(), order.end(), [](const Node* a, const Node* b) { return a->seq < b->seq; });
    std::vector<NodeRow> rows;
    for (const Node* n : order) {
        NodeRow r;
        r.id = n->id;
        r.name = n->caps.name;
        r.credential = n->caller.principal;
        r.state = n->state;
        if (newest) {
            for (std::size_t i = 0; i < newest->owner.size(); ++i)
                if (newest->owner[i] == n->id) r.images.push_back(static_cast<int>(i));
        } else if (lastFrame_) {
            for (const auto& t : lastFrame_->tiles)
                if (t.nodeId == n->id) r.images.push_back(t.image);
        }
        r.meanTileMs = tileMsOf(*n);
        r.residentBytes = n->lastBeat.residentBytes;
        r.residentBricks = n->lastBeat.residentBricks;
        r.glRenderer = n->caps.glRenderer;
        r.hardwareGpu = n->caps.hardwareGpu;
        r.heartbeatAge = std::chrono::milliseconds(msSince(n->lastHeartbeat, now));
        r.tilesAccepted = n->tilesAccepted;
        r.lastEpochDone = n->lastBeat.lastEpochDone;
        r.reason = n->reason;
        rows.push_back(std::move(r));
    }
    return rows;
}

CoordinatorStats Coordinator::stats() const {
    std::lock_guard lk(mu_);
    return stats_;
}

// ---------------------------------------------------------------- threads

void Coordinator::flushOrders() {
    std::lock_guard send(sendMu_);
    for (;;) {
        std::deque<Outgoing> batch;
        {
            std::lock_guard lk(mu_);
            batch.swap(outbox_);
        }
        if (batch.empty()) return;
        for (auto& o : batch) {
            bool ok = true;
            try {
                if (o.close)
                    o.sink->close(o.rejoin);
                else
                    ok = o.sink->push(o.order);
            } catch (const std::exception& e) {
                spdlog::warn("coordinator: work stream of {} failed: {}", o.nodeId, e.what());
                ok = false;
            }
            if (ok || o.close) continue;
            std::lock_guard lk(mu_);
            Node* n = find(o.nodeId);
            if (n && n->sink == o.sink && n->state != NodeState::Dead) {
                n->sink.reset();
                markDead(*n, "work stream closed");
            }
        }
    }
}

void Coordinator::monitorLoop() {
    // Poll often enough that a death is acted on within a few percent of the deadline.
    const auto period = std::clamp(std::min(options_.deadAfter, options_.heartbeatInterval) / 10,
                                   std::chrono::milliseconds(2), std::chrono::milliseconds(50));
    std::unique_lock lk(mu_);
    while (!stopping_) {
        monitorCv_.wait_for(lk, period, [&] { return stopping_; });
        if (stopping_) break;
        const auto now = Clock::now();
        for (auto& [id, n] : nodes_) {
            if (n.state == NodeState::Dead) continue;
            if (now - n.lastHeartbeat > options_.deadAfter) {
                markDead(n, "no heartbeat for " + std::to_string(msSince(n.lastHeartbeat, now)) +
                                " ms");
            } else if (options_.stallAfter.count() > 0 && now - n.lastProgress > options_.stallAfter &&
                       outstanding(id) > 0) {
                markDead(n, "no tile for " + std::to_string(msSince(n.lastProgress, now)) +
                                " ms while holding work");
            }
        }
        pruneDead(now);
        if (!outbox_.empty()) {
            lk.unlock();
            flushOrders();
            lk.lock();
        }
    }
}

void Coordinator::deliveryLoop() {
    std::unique_lock lk(mu_);
    for (;;) {
        deliverCv_.wait(lk, [&] { return stopping_ || !deliveries_.empty(); });
        if (stopping_) return;
        auto frame = std::move(deliveries_.front());
        deliveries_.pop_front();
        lk.unlock();
        try {
            consumer_(frame);
        } catch (const std::exception& e) {
            spdlog::error("coordinator: frame consumer failed on epoch {}: {}", frame->epoch, e.what());
        }
        lk.lock();
    }
}

}  // namespace lightbox::coordinator
