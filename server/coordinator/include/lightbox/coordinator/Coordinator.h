/// @brief The server's coordinator: node registry, numbered scene epochs, image assignment with
/// measured rebalancing, frame-coherent assembly (Agus et al. 2008 Fig. 6) and heartbeat failover.
#pragma once

#include "lightbox/cluster/Coordination.h"
#include "lightbox/coordinator/ClusterConfig.h"
#include "lightbox/display/DisplayModel.h"

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace lightbox::coordinator {

/// Every image of one epoch, all rendered for that epoch: what outputs may present.
struct Frame {
    std::uint64_t epoch = 0;
    cluster::SceneEpoch scene;
    std::shared_ptr<const display::DisplayModel> display;
    std::vector<cluster::RenderedTile> tiles;  ///< tiles[i].image == i, tiles[i].epoch == epoch
    /// submit() returned / the last tile arrived: the epoch's latency inside the server.
    std::chrono::steady_clock::time_point submittedAt, completedAt;
};

/// Called on the coordinator's delivery thread, at most once per complete epoch, in epoch order
/// (a consumer that falls behind skips the oldest undelivered frames: stats().framesSkipped).
using FrameConsumer = std::function<void(std::shared_ptr<const Frame>)>;

enum class NodeState {
    Joining,   ///< registered, work stream not open yet
    Active,    ///< gets work
    Draining,  ///< finishes what it holds, gets nothing new; its stream closes when done
    Dead,      ///< silent past the deadline, stream closed, removed or drained
};
std::string_view nodeStateName(NodeState s);

/// One row of the control page's node table.
struct NodeRow {
    std::string id, name;
    std::string credential;  ///< the principal that registered it (Caller::principal)
    NodeState state = NodeState::Joining;
    std::vector<int> images;  ///< assigned in the newest dispatched epoch
    double meanTileMs = 0;    ///< the coordinator's running mean of the node's tile times
    std::uint64_t residentBytes = 0;
    int residentBricks = 0;
    std::string glRenderer;
    bool hardwareGpu = false;
    std::chrono::milliseconds heartbeatAge{0};
    std::uint64_t tilesAccepted = 0;
    std::uint64_t lastEpochDone = 0;
    std::string reason;  ///< why it is dead
};

struct CoordinatorStats {
    std::uint64_t epochsSubmitted = 0, epochsCompleted = 0, epochsAbandoned = 0;
    std::uint64_t tilesReceived = 0, tilesDropped = 0;
    std::uint64_t droppedStale = 0;       ///< epoch complete, abandoned or never submitted
    std::uint64_t droppedUnassigned = 0;  ///< image not assigned to that node for that epoch
    std::uint64_t droppedBadSize = 0;     ///< size or byte count not the display's
    std::uint64_t droppedDuplicate = 0;   ///< image already received for that epoch
    std::uint64_t droppedForeign = 0;     ///< sent over another node's credential or connection
    std::uint64_t reassignments = 0;      ///< re-issue events (a node died holding work)
    std::uint64_t reassignedImages = 0;
    std::uint64_t nodesDied = 0;
    std::uint64_t deadRowsPruned = 0;  ///< dead rows dropped (replaced, aged out or over the cap)
    /// Complete frames not handed to the consumer because it was still busy with older ones
    /// and newer ones had completed (the backlog is capped at maxPendingEpochs).
    std::uint64_t framesSkipped = 0;
};

struct CoordinatorOptions {
    std::chrono::milliseconds heartbeatInterval{250};
    std::chrono::milliseconds deadAfter{750};
    std::chrono::milliseconds stallAfter{0};
    int expectedNodes = 1;
    int maxPendingEpochs = 4;
    RebalanceConfig rebalance;
    /// Dead rows stay in the node table (with their reason) until the same node registers
    /// again, until they have been dead this long, or while more than maxDeadRows are dead
    /// (the longest dead go first).
    std::chrono::milliseconds deadRowLifetime{std::chrono::minutes(10)};
    int maxDeadRows = 16;

    static CoordinatorOptions from(const ClusterConfig& c);
};

/// Thread-safe: the transport calls the CoordinatorService methods from its own threads; the
/// server calls submit and the queries from any thread. Work orders are pushed in epoch order
/// per node, outside the coordinator's lock; frames go to the consumer on one delivery thread.
class Coordinator final : public cluster::CoordinatorService {
public:
    explicit Coordinator(CoordinatorOptions options, FrameConsumer consumer = {});
    ~Coordinator() override;
    Coordinator(const Coordinator&) = delete;
    Coordinator& operator=(const Coordinator&) = delete;

    // cluster::CoordinatorService
    /// A node that registers again replaces its own rows: every dead row of the same name and
    /// principal, and, for a per-node principal (non-empty), its living rows too (one
    /// credential is one node: a restarted node's old row is gone at once, its images
    /// re-issued).
    cluster::Registration registerNode(const cluster::NodeCapabilities& caps,
                                       const cluster::Caller& caller = {}) override;
    /// Throws TransportError for an unknown or dead node (its sink is closed), ForeignNodeError
    /// when `caller` is not the one that registered it (the sink is closed, the node's own
    /// stream is untouched).
    void workStreamOpened(const std::string& nodeId, std::shared_ptr<cluster::WorkOrderSink> sink,
                          const cluster::Caller& caller = {}) override;
    void workStreamClosed(const std::string& nodeId) override;
    /// Throws TransportError for an unknown or dead node: it must register again;
    /// ForeignNodeError for another caller's node.
    void heartbeat(const cluster::Heartbeat& beat, const cluster::Caller& caller = {}) override;
    /// ForeignNodeError for a tile naming another caller's node (dropped, counted).
    void tileReceived(cluster::RenderedTile tile, const cluster::Caller& caller = {}) override;

    /// A new epoch (strictly increasing, from 1), sent to the active nodes at once (or once
    /// expectedNodes are active). Throws display::ConfigError for a display it cannot parse.
    /// measured = false: its tile times do not steer the rebalancing (a one-image preview's
    /// tile, with its working-set change, says little about a node's share of the display).
    std::uint64_t submit(std::string datasetId, std::string displayJson, std::string sceneJson,
                         bool measured = true);

    /// Sends work out now, with the nodes there are, instead of waiting for expectedNodes.
    void startNow();

    /// No new work for the node; its stream is closed once what it holds has arrived.
    /// Throws std::invalid_argument for an unknown id.
    void drain(const std::string& nodeId);
    /// Closes the node's stream, re-issues its missing images and forgets it.
    void remove(const std::string& nodeId);

    /// The newest complete frame (nullptr before the first): what outputs show while a node is
    /// late, so that no output mixes epochs.
    std::shared_ptr<const Frame> lastCompleteFrame() const;
    /// Waits until a frame of epoch >= minEpoch is complete; nullptr on timeout.
    std::shared_ptr<const Frame> waitForFrame(std::uint64_t minEpoch,
                                              std::chrono::milliseconds timeout) const;
    /// Waits until at least n nodes are active; false on timeout.
    bool waitForActiveNodes(int n, std::chrono::milliseconds timeout) const;

    std::vector<NodeRow> nodeTable() const;
    CoordinatorStats stats() const;

    /// Closes every open stream and stops the monitor and delivery threads (the destructor
    /// calls it). Idempotent.
    void shutdown();

private:
    using Clock = std::chrono::steady_clock;

    struct Node {
        std::string id;
        std::uint64_t seq = 0;  ///< registration order: the order of contiguous ranges
        cluster::NodeCapabilities caps;
        NodeState state = NodeState::Joining;
        std::shared_ptr<cluster::WorkOrderSink> sink;
        bool closeQueued = false;
        Clock::time_point lastHeartbeat, lastProgress;
        cluster::Heartbeat lastBeat;
        double measuredMs = 0;  ///< running mean over epochs of the per-epoch mean tile time
        int samples = 0;        ///< tiles folded into measuredMs
        double epochSumMs = 0;  ///< tile times since the last completed epoch
        int epochTiles = 0;
        std::uint64_t tilesAccepted = 0;
        std::string reason;
        cluster::Caller caller;  ///< who registered it: every later call must be the same
        Clock::time_point diedAt;
    };

    struct Pending {
        cluster::SceneEpoch scene;
        std::shared_ptr<const display::DisplayModel> display;
        std::vector<std::string> owner;  ///< per image: node id, "" while unassigned
        std::vector<cluster::RenderedTile> tiles;
        std::vector<bool> have;
        std::chrono::steady_clock::time_point submittedAt;
        int received = 0;
        bool dispatched = false;
        bool measured = true;
    };

    struct Outgoing {
        std::string nodeId;
        std::shared_ptr<cluster::WorkOrderSink> sink;
        cluster::WorkOrder order;
        bool close = false;
        bool rejoin = false;  ///< the node was declared dead: it should register again
    };

    struct Plan {
        std::vector<std::string> ids;
        std::vector<int> counts;
        int images = -1;
    };

    // All below run with mu_ held.
    Node* find(const std::string& id);
    std::vector<Node*> activeNodes();
    double tileMsOf(const Node& n) const;
    std::vector<int> planCounts(const std::vector<Node*>& nodes, int images);
    void dispatch(std::uint64_t epoch, Pending& p);
    void sendImages(std::uint64_t epoch, Pending& p, const std::vector<int>& images,
                    const std::vector<Node*>& nodes, const std::vector<int>& counts);
    void assignOrphans();
    void tryStart();
    void complete(std::uint64_t epoch);
    void abandon(std::map<std::uint64_t, Pending>::iterator it);
    int outstanding(const std::string& id) const;
    void closeDrained();
    void queueClose(Node& n, bool rejoin = false);
    void markDead(Node& n, const std::string& reason);
    /// Throws ForeignNodeError unless `caller` registered `n`.
    void requireOwner(const Node& n, const cluster::Caller& caller) const;
    /// Drops dead rows by the rule of CoordinatorOptions::deadRowLifetime / maxDeadRows.
    void pruneDead(Clock::time_point now);

    void flushOrders();
    void monitorLoop();
    void deliveryLoop();

    const CoordinatorOptions options_;
    const FrameConsumer consumer_;
    const std::string salt_;  ///< makes node ids unique across server restarts

    mutable std::mutex mu_;
    mutable std::condition_variable changed_;  ///< frames completed, nodes became active
    std::map<std::string, Node> nodes_;
    std::uint64_t nextSeq_ = 1;
    std::map<std::uint64_t, Pending> pending_;
    std::uint64_t nextEpoch_ = 1;
    std::uint64_t lastComplete_ = 0;
    std::shared_ptr<const Frame> lastFrame_;
    /// Parsed displays by their JSON (a few: the control page alternates preview and display).
    std::map<std::string, std::shared_ptr<const display::DisplayModel>> displays_;
    Plan plan_;
    bool started_ = false;
    bool stopping_ = false;
    CoordinatorStats stats_;
    std::deque<Outgoing> outbox_;
    std::deque<std::shared_ptr<const Frame>> deliveries_;
    std::condition_variable deliverCv_, monitorCv_;

    std::mutex sendMu_;  ///< one thread at a time empties outbox_, so orders keep their order
    std::thread monitor_, delivery_;
};

}  // namespace lightbox::coordinator
