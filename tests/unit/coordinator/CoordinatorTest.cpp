/// @brief The coordinator through its CoordinatorService interface, with in-test nodes: balanced
/// start, measured rebalancing, frame coherence, failover, joining, draining and stale tiles.
#include "FakeCluster.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <cstdio>
#include <random>

using namespace lightbox::coordinator;
using namespace lightbox::coordinator::test;
using lightbox::cluster::RenderedTile;

namespace {

constexpr int kImages = 96;

CoordinatorOptions fastOptions(int expected = 1) {
    CoordinatorOptions o;
    o.heartbeatInterval = 20ms;
    o.deadAfter = 150ms;
    o.expectedNodes = expected;
    o.maxPendingEpochs = 4;
    return o;
}

/// Collects delivered frames and checks each one for coherence as it arrives.
struct FrameLog {
    std::mutex mu;
    std::condition_variable cv;
    std::vector<std::shared_ptr<const Frame>> frames;
    std::vector<std::string> problems;

    FrameConsumer consumer() {
        return [this](std::shared_ptr<const Frame> f) {
            std::lock_guard lk(mu);
            check(*f);
            frames.push_back(std::move(f));
            cv.notify_all();
        };
    }
    void check(const Frame& f) {
        auto bad = [&](const std::string& why) {
            problems.push_back("epoch " + std::to_string(f.epoch) + ": " + why);
        };
        if (!frames.empty() && frames.back()->epoch >= f.epoch) bad("delivered out of order");
        if (f.scene.epoch != f.epoch) bad("scene of another epoch");
        if (f.completedAt < f.submittedAt) bad("completed before it was submitted");
        if (int(f.tiles.size()) != kImages) bad("not every image");
        for (int i = 0; i < int(f.tiles.size()); ++i) {
            const auto& t = f.tiles[i];
            if (t.image != i) bad("tile " + std::to_string(i) + " holds image " + std::to_string(t.image));
            if (t.epoch != f.epoch) bad("tile " + std::to_string(i) + " of epoch " + std::to_string(t.epoch));
            if (t.pixels != pattern(f.epoch, i, t.width, t.height))
                bad("tile " + std::to_string(i) + " pixels are not this epoch's");
        }
    }
    std::vector<std::uint64_t> epochs() {
        std::lock_guard lk(mu);
        std::vector<std::uint64_t> e;
        for (auto& f : frames) e.push_back(f->epoch);
        return e;
    }
};

/// Every image of the epoch appears in exactly one of the sinks' orders, in contiguous runs.
void expectPartition(const std::vector<FakeNode*>& nodes, std::uint64_t epoch) {
    std::vector<int> seen(kImages, 0);
    for (auto* n : nodes)
        for (auto& o : n->sink().ordersFor(epoch)) {
            for (std::size_t k = 1; k < o.order.images.size(); ++k)
                EXPECT_EQ(o.order.images[k], o.order.images[k - 1] + 1) << "not contiguous";
            for (int i : o.order.images) ++seen[i];
        }
    for (int i = 0; i < kImages; ++i) EXPECT_EQ(seen[i], 1) << "image " << i << " epoch " << epoch;
}

std::uint64_t submitSmall(Coordinator& c) {
    return c.submit("ct", smallLightFieldJson(), R"({"mode": "dvr"})");
}

}  // namespace

TEST(Coordinator, StartsBalancedOnceTheExpectedNodesAreActive) {
    Coordinator c(fastOptions(3));
    FakeNode a(c, "a", 0.2), b(c, "b", 0.2), d(c, "d", 0.2);
    a.start();
    b.start();
    const auto e1 = submitSmall(c);
    EXPECT_EQ(e1, 1u);
    std::this_thread::sleep_for(30ms);
    EXPECT_TRUE(a.sink().orders().empty()) << "work went out before the expected nodes joined";
    d.start();
    ASSERT_NE(c.waitForFrame(e1, 5s), nullptr);
    // Registration order, contiguous equal ranges: neighbouring projectors on one node.
    EXPECT_EQ(a.sink().imagesFor(e1), (std::set<int>{[] {
                  std::set<int> s;
                  for (int i = 0; i < 32; ++i) s.insert(i);
                  return s;
              }()}));
    EXPECT_EQ(*b.sink().imagesFor(e1).begin(), 32);
    EXPECT_EQ(*b.sink().imagesFor(e1).rbegin(), 63);
    EXPECT_EQ(*d.sink().imagesFor(e1).begin(), 64);
    EXPECT_EQ(*d.sink().imagesFor(e1).rbegin(), 95);
    expectPartition({&a, &b, &d}, e1);
    const auto e2 = submitSmall(c);
    EXPECT_EQ(e2, 2u);
    ASSERT_NE(c.waitForFrame(e2, 5s), nullptr);
}

TEST(Coordinator, RebalancesTowardsAThreeTimesFasterNodeWithoutFlapping) {
    auto opts = fastOptions(2);
    opts.rebalance.hysteresis = 0.1;
    opts.rebalance.minSamples = 4;
    Coordinator c(opts);
    FakeNode slow(c, "slow", 1.5), fast(c, "fast", 0.5);
    slow.setJitter(0.04);  // what each reports wobbles by +-4%: no reason to move ranges
    fast.setJitter(0.04);
    slow.start();
    fast.start();
    std::vector<std::pair<int, int>> split;
    for (int k = 0; k < 10; ++k) {
        const auto e = submitSmall(c);
        ASSERT_NE(c.waitForFrame(e, 10s), nullptr) << "epoch " << e;
        split.emplace_back(int(slow.sink().imagesFor(e).size()), int(fast.sink().imagesFor(e).size()));
        expectPartition({&slow, &fast}, e);
    }
    EXPECT_EQ(split.front(), std::make_pair(48, 48));
    const auto [s, f] = split.back();
    // Speeds 1:3 -> 24:72 (analytic); rounding and jitter allow a couple of images.
    EXPECT_NEAR(double(f) / s, 3.0, 0.35) << s << " / " << f;
    // Hysteresis: after the move, the split stays put.
    for (std::size_t k = 3; k < split.size(); ++k) EXPECT_EQ(split[k], split.back()) << "epoch " << k + 1;
    const auto table = c.nodeTable();
    ASSERT_EQ(table.size(), 2u);
    EXPECT_NEAR(table[0].meanTileMs, 1.5, 0.15);
    EXPECT_NEAR(table[1].meanTileMs, 0.5, 0.05);
}

// The control page's preview epochs are submitted unmeasured: their tile times must not move
// the light field's ranges, however different the nodes report.
TEST(Coordinator, UnmeasuredEpochsDoNotSteerTheRebalancing) {
    auto opts = fastOptions(2);
    opts.rebalance.minSamples = 4;
    Coordinator c(opts);
    FakeNode slow(c, "slow", 1.5), fast(c, "fast", 0.5);
    slow.start();
    fast.start();
    for (int k = 0; k < 6; ++k) {
        const auto e = c.submit("ct", smallLightFieldJson(), R"({"mode": "dvr"})", /*measured=*/false);
        ASSERT_NE(c.waitForFrame(e, 10s), nullptr) << "epoch " << e;
        EXPECT_EQ(slow.sink().imagesFor(e).size(), 48u) << "epoch " << e;
    }
    // Measured epochs then move the ranges towards the fast node.
    std::uint64_t e = 0;
    for (int k = 0; k < 4; ++k) {
        e = submitSmall(c);
        ASSERT_NE(c.waitForFrame(e, 10s), nullptr);
    }
    EXPECT_LT(slow.sink().imagesFor(e).size(), 40u);
}

TEST(Coordinator, StaticPolicyKeepsEqualRanges) {
    auto opts = fastOptions(2);
    opts.rebalance.policy = RebalancePolicy::Static;
    Coordinator c(opts);
    FakeNode slow(c, "slow", 1.0), fast(c, "fast", 0.3);
    slow.start();
    fast.start();
    for (int k = 0; k < 5; ++k) {
        const auto e = submitSmall(c);
        ASSERT_NE(c.waitForFrame(e, 10s), nullptr);
        EXPECT_EQ(slow.sink().imagesFor(e).size(), 48u);
        EXPECT_EQ(fast.sink().imagesFor(e).size(), 48u);
    }
}

TEST(Coordinator, FramesNeverMixEpochsUnderRandomDelays) {
    FrameLog log;
    auto opts = fastOptions(3);
    opts.maxPendingEpochs = 3;
    Coordinator c(opts, log.consumer());
    FakeNode a(c, "a", 0.1), b(c, "b", 0.1), d(c, "d", 0.1);
    a.setSpread(8, 1);  // 0.1 .. 0.9 ms per tile, different on every tile and node
    b.setSpread(8, 2);
    d.setSpread(8, 3);
    a.start();
    b.start();
    d.start();
    std::mt19937 rng(11);
    std::uint64_t last = 0;
    for (int k = 0; k < 40; ++k) {
        last = submitSmall(c);
        std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 25));
    }
    ASSERT_NE(c.waitForFrame(last, 20s), nullptr);
    // The consumer runs on its own thread: let it take the last frame.
    {
        std::unique_lock lk(log.mu);
        log.cv.wait_for(lk, 5s, [&] { return !log.frames.empty() && log.frames.back()->epoch == last; });
    }
    const auto delivered = log.epochs();
    for (auto& p : log.problems) ADD_FAILURE() << p;
    ASSERT_FALSE(delivered.empty());
    EXPECT_EQ(delivered.back(), last);
    EXPECT_TRUE(std::is_sorted(delivered.begin(), delivered.end()));
    EXPECT_EQ(std::adjacent_find(delivered.begin(), delivered.end()), delivered.end()) << "twice";
    const auto st = c.stats();
    EXPECT_EQ(st.epochsSubmitted, 40u);
    EXPECT_EQ(st.epochsCompleted, delivered.size() + st.framesSkipped);
    EXPECT_EQ(st.epochsCompleted + st.epochsAbandoned, 40u);
    // Every delivered frame took 96 accepted tiles; abandoned epochs took some more.
    EXPECT_GE(st.tilesReceived - st.tilesDropped, st.epochsCompleted * kImages);
    EXPECT_EQ(c.lastCompleteFrame()->epoch, last);
}

TEST(Coordinator, SilentNodesImagesAreReassignedWithinASecondOfItsDeadline) {
    FrameLog log;
    auto opts = fastOptions(3);
    Coordinator c(opts, log.consumer());
    FakeNode a(c, "a", 2.0), b(c, "b", 2.0), d(c, "d", 2.0);
    a.start();
    b.start();
    d.start();
    const auto e1 = submitSmall(c);
    ASSERT_NE(c.waitForFrame(e1, 10s), nullptr);

    // b hangs mid-epoch, 4 tiles in.
    b.silenceAfter(e1 + 1, 4);
    const auto e2 = submitSmall(c);
    const std::set<int> bImages = b.sink().imagesFor(e2);
    ASSERT_EQ(bImages.size(), 32u);
    while (b.sentFor(e2).size() < 4) std::this_thread::sleep_for(1ms);
    std::this_thread::sleep_for(opts.heartbeatInterval * 2);  // its last heartbeat is behind it
    const auto deadline = b.lastBeat() + opts.deadAfter;

    auto reissued = [&](FakeNode& n) {
        std::set<int> s;
        for (auto& o : n.sink().ordersFor(e2))
            for (int i : o.order.images)
                if (bImages.count(i)) s.insert(i);
        return s;
    };
    auto covered = [&] {
        auto s = reissued(a);
        auto t = reissued(d);
        s.insert(t.begin(), t.end());
        return s;
    };
    // b stopped after 4 tiles: the rest of its range is what must be re-issued.
    std::set<int> missing;
    const auto sent = b.sentFor(e2);
    ASSERT_EQ(sent.size(), 4u);
    std::set_difference(bImages.begin(), bImages.end(), sent.begin(), sent.end(),
                        std::inserter(missing, missing.begin()));
    const auto start = Clock::now();
    while (covered() != missing && Clock::now() - start < 5s) std::this_thread::sleep_for(1ms);
    // Re-issued orders carry exactly the images b had not delivered, split over the two
    // equally fast survivors.
    ASSERT_EQ(covered(), missing);
    EXPECT_LE(std::abs(int(reissued(a).size()) - int(reissued(d).size())), 1);
    Clock::time_point firstReissue = Clock::time_point::max();
    for (FakeNode* n : {&a, &d})
        for (auto& o : n->sink().ordersFor(e2))
            if (std::any_of(o.order.images.begin(), o.order.images.end(),
                            [&](int i) { return bImages.count(i) > 0; }))
                firstReissue = std::min(firstReissue, o.at);
    // The issue's bound: within 1 s of the deadline (the monitor polls every few ms).
    const auto lateMs = std::chrono::duration<double, std::milli>(firstReissue - deadline).count();
    RecordProperty("reissue_after_deadline_ms", std::to_string(lateMs));
    std::printf("re-issued %.1f ms after the deadline\n", lateMs);
    EXPECT_LT(firstReissue - deadline, 1s);
    EXPECT_GT(firstReissue, deadline - opts.heartbeatInterval) << "declared dead before its deadline";
    for (FakeNode* n : {&a, &d}) {
        const auto orders = n->sink().ordersFor(e2);
        for (std::size_t k = 1; k < orders.size(); ++k)
            for (int i : orders[k].order.images) EXPECT_TRUE(missing.count(i)) << i;
    }

    const auto f2 = c.waitForFrame(e2, 10s);
    ASSERT_NE(f2, nullptr) << "no complete frame after the failover";
    EXPECT_EQ(f2->epoch, e2);
    for (int i : missing) EXPECT_NE(f2->tiles[i].nodeId, b.id());

    const auto e3 = submitSmall(c);
    ASSERT_NE(c.waitForFrame(e3, 10s), nullptr);
    EXPECT_TRUE(b.sink().ordersFor(e3).empty()) << "a dead node got new work";
    EXPECT_EQ(a.sink().imagesFor(e3).size() + d.sink().imagesFor(e3).size(), size_t(kImages));
    EXPECT_TRUE(b.sink().closedForRejoin()) << "a silent node is asked to register again";

    const auto table = c.nodeTable();
    ASSERT_EQ(table.size(), 3u);
    EXPECT_EQ(table[1].state, NodeState::Dead);
    EXPECT_NE(table[1].reason.find("no heartbeat"), std::string::npos) << table[1].reason;
    EXPECT_TRUE(table[1].images.empty());
    EXPECT_EQ(table[0].state, NodeState::Active);
    const auto st = c.stats();
    EXPECT_EQ(st.nodesDied, 1u);
    EXPECT_EQ(st.reassignments, 1u);
    EXPECT_EQ(st.reassignedImages, missing.size());
    for (auto& p : log.problems) ADD_FAILURE() << p;
    // A hung node that wakes up is told to register again.
    lightbox::cluster::Heartbeat hb;
    hb.nodeId = b.id();
    EXPECT_THROW(c.heartbeat(hb), lightbox::cluster::TransportError);
}

TEST(Coordinator, ClosedStreamIsADeadNodeAtOnce) {
    auto opts = fastOptions(2);
    opts.deadAfter = 60s;  // only the stream can tell
    Coordinator c(opts);
    FakeNode a(c, "a", 1.0), b(c, "b", 1.0);
    a.start();
    b.start();
    b.silenceAfter(1, 2);
    const auto e1 = submitSmall(c);
    while (b.sentFor(e1).size() < 2) std::this_thread::sleep_for(1ms);
    c.workStreamClosed(b.id());
    ASSERT_NE(c.waitForFrame(e1, 10s), nullptr);
    EXPECT_EQ(c.nodeTable()[1].reason, "work stream closed");
    EXPECT_EQ(c.stats().reassignments, 1u);
}

TEST(Coordinator, JoiningNodeGetsWorkAndTakesOrphans) {
    Coordinator c(fastOptions(1));
    FakeNode a(c, "a", 0.2);
    a.start();
    const auto e1 = submitSmall(c);
    ASSERT_NE(c.waitForFrame(e1, 5s), nullptr);
    EXPECT_EQ(a.sink().imagesFor(e1).size(), size_t(kImages));

    FakeNode b(c, "b", 0.2);
    b.start();
    const auto e2 = submitSmall(c);
    ASSERT_NE(c.waitForFrame(e2, 5s), nullptr);
    EXPECT_EQ(a.sink().imagesFor(e2).size(), 48u);
    EXPECT_EQ(b.sink().imagesFor(e2).size(), 48u);

    // Both hang: the epoch is left without nodes; a node joining later finishes it.
    a.silenceAfter(e2 + 1, 1);
    b.silenceAfter(e2 + 1, 1);
    const auto e3 = submitSmall(c);
    ASSERT_TRUE(a.sink().waitClosed(5s));
    ASSERT_TRUE(b.sink().waitClosed(5s));
    EXPECT_EQ(c.lastCompleteFrame()->epoch, e2) << "outputs keep the last complete frame";
    FakeNode d(c, "d", 0.2);
    d.start();
    const auto f3 = c.waitForFrame(e3, 5s);
    ASSERT_NE(f3, nullptr);
    const auto dImages = d.sink().imagesFor(e3);
    EXPECT_FALSE(dImages.empty());
    EXPECT_LT(dImages.size(), size_t(kImages));
    for (int i = 0; i < kImages; ++i)
        EXPECT_EQ(f3->tiles[i].nodeId == d.id(), dImages.count(i) > 0) << i;
}

TEST(Coordinator, DrainStopsNewWorkAndClosesTheStreamWhenDone) {
    Coordinator c(fastOptions(2));
    FakeNode a(c, "a", 0.3), b(c, "b", 1.0);
    a.start();
    b.start();
    const auto e1 = submitSmall(c);
    c.drain(b.id());  // b holds 48 images of e1: it finishes them first
    EXPECT_FALSE(b.sink().closed());
    const auto f1 = c.waitForFrame(e1, 10s);
    ASSERT_NE(f1, nullptr);
    EXPECT_EQ(f1->epoch, e1);
    EXPECT_EQ(f1->tiles[95].nodeId, b.id());
    ASSERT_TRUE(b.sink().waitClosed(5s));
    EXPECT_FALSE(b.sink().closedForRejoin()) << "a drained node leaves";
    const auto e2 = submitSmall(c);
    ASSERT_NE(c.waitForFrame(e2, 10s), nullptr);
    EXPECT_TRUE(b.sink().ordersFor(e2).empty());
    EXPECT_EQ(a.sink().imagesFor(e2).size(), size_t(kImages));
    EXPECT_EQ(c.nodeTable()[1].state, NodeState::Draining);
    c.workStreamClosed(b.id());
    EXPECT_EQ(c.nodeTable()[1].state, NodeState::Dead);
    EXPECT_EQ(c.nodeTable()[1].reason, "drained");
    EXPECT_EQ(c.stats().reassignments, 0u);
    EXPECT_THROW(c.drain("node-unknown"), std::invalid_argument);
}

TEST(Coordinator, StaleWrongAndForeignTilesAreDroppedAndCounted) {
    FrameLog log;
    auto opts = fastOptions(1);
    opts.deadAfter = 60s;  // this hand-driven node sends no heartbeats
    Coordinator c(opts, log.consumer());
    lightbox::cluster::NodeCapabilities caps;
    caps.name = "manual";
    const auto id = c.registerNode(caps).nodeId;
    auto sink = std::make_shared<RecordingSink>();
    c.workStreamOpened(id, sink);
    auto tile = [&](std::uint64_t epoch, int image, int w = 16, int h = 12) {
        RenderedTile t;
        t.nodeId = id;
        t.epoch = epoch;
        t.image = image;
        t.width = w;
        t.height = h;
        t.pixels = pattern(epoch, image, w, h);
        t.renderMs = 1;
        return t;
    };
    auto sendAll = [&](std::uint64_t epoch) {
        for (int i = 0; i < kImages; ++i) c.tileReceived(tile(epoch, i));
    };

    const auto e1 = submitSmall(c);
    ASSERT_EQ(sink->imagesFor(e1).size(), size_t(kImages));
    c.tileReceived(tile(e1 + 7, 0));                 // never submitted
    auto foreign = tile(e1, 0);
    foreign.nodeId = "node-someone-else";
    c.tileReceived(foreign);                         // not assigned to that node
    c.tileReceived(tile(e1, kImages));               // no such image
    c.tileReceived(tile(e1, 1, 16, 11));             // wrong size
    auto shortTile = tile(e1, 2);
    shortTile.pixels.pop_back();
    c.tileReceived(shortTile);                       // wrong byte count
    c.tileReceived(tile(e1, 3));
    c.tileReceived(tile(e1, 3));                     // duplicate
    auto s = c.stats();
    EXPECT_EQ(s.tilesReceived, 7u);
    EXPECT_EQ(s.droppedStale, 1u);
    EXPECT_EQ(s.droppedUnassigned, 2u);
    EXPECT_EQ(s.droppedBadSize, 2u);
    EXPECT_EQ(s.droppedDuplicate, 1u);
    EXPECT_EQ(s.tilesDropped, 6u);
    EXPECT_EQ(c.lastCompleteFrame(), nullptr);

    sendAll(e1);  // 95 new, image 3 again
    ASSERT_NE(c.waitForFrame(e1, 1s), nullptr);
    c.tileReceived(tile(e1, 5));  // the epoch is complete: stale
    EXPECT_EQ(c.stats().droppedStale, 2u);

    // Agus et al. 2008 Fig. 6: e2 is late, e3 completes first: e2 is abandoned, never shown.
    const auto e2 = submitSmall(c);
    const auto e3 = submitSmall(c);
    for (int i = 0; i < kImages / 2; ++i) c.tileReceived(tile(e2, i));
    EXPECT_EQ(c.lastCompleteFrame()->epoch, e1) << "outputs show the last complete epoch";
    sendAll(e3);
    ASSERT_NE(c.waitForFrame(e3, 1s), nullptr);
    EXPECT_EQ(c.lastCompleteFrame()->epoch, e3);
    c.tileReceived(tile(e2, kImages - 1));  // the abandoned epoch's last tile: stale
    s = c.stats();
    EXPECT_EQ(s.droppedStale, 3u);
    EXPECT_EQ(s.epochsCompleted, 2u);
    EXPECT_EQ(s.epochsAbandoned, 1u);
    {
        std::unique_lock lk(log.mu);
        log.cv.wait_for(lk, 2s, [&] { return log.frames.size() == 2; });
    }
    EXPECT_EQ(log.epochs(), (std::vector<std::uint64_t>{e1, e3}));
    for (auto& p : log.problems) ADD_FAILURE() << p;
}

TEST(Coordinator, TooManyPendingEpochsAbandonTheOldest) {
    auto opts = fastOptions(1);
    opts.maxPendingEpochs = 2;
    opts.deadAfter = 60s;
    Coordinator c(opts);
    const auto id = c.registerNode({}).nodeId;
    c.workStreamOpened(id, std::make_shared<RecordingSink>());
    for (int k = 0; k < 5; ++k) submitSmall(c);
    EXPECT_EQ(c.stats().epochsAbandoned, 3u);
    RenderedTile t;
    t.nodeId = id;
    t.epoch = 1;
    t.width = 16;
    t.height = 12;
    t.pixels.resize(16 * 12 * 4);
    c.tileReceived(t);
    EXPECT_EQ(c.stats().droppedStale, 1u);
}

TEST(Coordinator, UnknownNodesAreRefusedAndIdsAreUnique) {
    auto opts = fastOptions(1);
    opts.deadAfter = 60s;
    Coordinator c(opts);
    lightbox::cluster::Heartbeat hb;
    hb.nodeId = "node-1";
    EXPECT_THROW(c.heartbeat(hb), lightbox::cluster::TransportError);
    auto sink = std::make_shared<RecordingSink>();
    EXPECT_THROW(c.workStreamOpened("node-1", sink), lightbox::cluster::TransportError);
    EXPECT_TRUE(sink->closed());
    const auto r1 = c.registerNode({}), r2 = c.registerNode({});
    EXPECT_NE(r1.nodeId, r2.nodeId);
    EXPECT_EQ(r1.heartbeatInterval, 20ms);
    Coordinator other(fastOptions(1));
    EXPECT_NE(other.registerNode({}).nodeId, r1.nodeId) << "ids must differ across restarts";
    EXPECT_THROW(c.submit("ct", "{ not json", "{}"), lightbox::display::ConfigError);
    c.remove(r1.nodeId);
    EXPECT_EQ(c.nodeTable().size(), 1u);
}

TEST(Coordinator, NodeThatHeartbeatsButSendsNoTilesIsHungAfterTheStallDeadline) {
    auto opts = fastOptions(2);
    opts.deadAfter = 60s;      // its heartbeats keep coming
    opts.stallAfter = 400ms;   // but no tile for this long while it holds work
    Coordinator c(opts);
    FakeNode a(c, "a", 0.5), b(c, "b", 0.5);
    a.start();
    b.start();
    const auto e1 = submitSmall(c);
    ASSERT_NE(c.waitForFrame(e1, 5s), nullptr);
    // Idle for longer than the stall deadline: holding no work, b is not hung.
    std::this_thread::sleep_for(600ms);
    EXPECT_EQ(c.nodeTable()[1].state, NodeState::Active);
    b.stickRenderer();
    const auto e2 = submitSmall(c);
    const auto f2 = c.waitForFrame(e2, 10s);
    ASSERT_NE(f2, nullptr);
    const auto row = c.nodeTable()[1];
    EXPECT_EQ(row.state, NodeState::Dead);
    EXPECT_NE(row.reason.find("while holding work"), std::string::npos) << row.reason;
    for (const auto& t : f2->tiles) EXPECT_EQ(t.nodeId, a.id());
}

TEST(Coordinator, ReopenedStreamGetsWhatTheNodeStillOwes) {
    auto opts = fastOptions(1);
    opts.deadAfter = 60s;
    Coordinator c(opts);
    const auto id = c.registerNode({}).nodeId;
    auto first = std::make_shared<RecordingSink>();
    c.workStreamOpened(id, first);
    EXPECT_TRUE(c.waitForActiveNodes(1, 1s));
    EXPECT_FALSE(c.waitForActiveNodes(2, 20ms));
    const auto e1 = submitSmall(c);
    for (int i = 0; i < 90; ++i) {
        RenderedTile t;
        t.nodeId = id;
        t.epoch = e1;
        t.image = i;
        t.width = 16;
        t.height = 12;
        t.pixels = pattern(e1, i, 16, 12);
        c.tileReceived(std::move(t));
    }
    lightbox::cluster::Heartbeat hb;
    hb.nodeId = id;
    hb.residentBytes = 123456789;
    hb.residentBricks = 42;
    hb.lastEpochDone = 0;
    c.heartbeat(hb);
    EXPECT_EQ(c.nodeTable()[0].residentBytes, 123456789u);
    EXPECT_EQ(c.nodeTable()[0].residentBricks, 42);
    EXPECT_LT(c.nodeTable()[0].heartbeatAge, 10s);
    auto second = std::make_shared<RecordingSink>();
    c.workStreamOpened(id, second);
    EXPECT_TRUE(first->closed()) << "the replaced stream is ended";
    ASSERT_EQ(second->ordersFor(e1).size(), 1u);
    EXPECT_EQ(second->ordersFor(e1)[0].order.images, (std::vector<int>{90, 91, 92, 93, 94, 95}));
    EXPECT_EQ(second->ordersFor(e1)[0].order.scene.displayJson, smallLightFieldJson());
    const auto row = c.nodeTable()[0];
    EXPECT_EQ(row.images.size(), size_t(kImages));
    EXPECT_EQ(row.tilesAccepted, 90u);
}

TEST(Coordinator, StartNowSendsWorkWithoutTheExpectedNodes) {
    Coordinator c(fastOptions(3));
    FakeNode a(c, "a", 0.1);
    a.start();
    const auto e1 = submitSmall(c);
    const auto e2 = submitSmall(c);
    std::this_thread::sleep_for(20ms);
    EXPECT_TRUE(a.sink().orders().empty());
    c.startNow();
    const auto f = c.waitForFrame(e2, 5s);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->epoch, e2);
    EXPECT_TRUE(a.sink().ordersFor(e1).empty()) << "the superseded epoch is not sent";
    EXPECT_EQ(c.stats().epochsAbandoned, 1u);
}

// A node that keeps dying and registering again (a flapping link, a loaded host) leaves one
// row: each registration replaces its dead row. The rule is by name and credential, so the
// other node's row stays.
TEST(Coordinator, FlappingNodeLeavesOneRow) {
    auto opts = fastOptions(1);
    Coordinator c(opts);
    FakeNode a(c, "a", 0.1);
    a.start();
    std::string lastId;
    for (int flap = 0; flap < 5; ++flap) {
        FakeNode b(c, "b", 0.1);
        b.start();
        lastId = b.id();
        ASSERT_TRUE(c.waitForActiveNodes(2, 5s));
        b.silence();  // dead after 150 ms
        ASSERT_TRUE(b.sink().waitClosed(5s)) << "flap " << flap << ": never declared dead";
    }
    FakeNode b(c, "b", 0.1);
    b.start();
    ASSERT_TRUE(c.waitForActiveNodes(2, 5s));
    const auto table = c.nodeTable();
    ASSERT_EQ(table.size(), 2u);
    EXPECT_EQ(table[0].name, "a");
    EXPECT_EQ(table[1].name, "b");
    EXPECT_EQ(table[1].id, b.id());
    EXPECT_EQ(table[1].state, NodeState::Active);
    EXPECT_EQ(c.stats().nodesDied, 5u);
    EXPECT_EQ(c.stats().deadRowsPruned, 5u);
    // The dead ids stay dead: an old id cannot come back.
    lightbox::cluster::Heartbeat hb;
    hb.nodeId = lastId;
    EXPECT_THROW(c.heartbeat(hb), lightbox::cluster::TransportError);
}

// Dead rows of nodes that never come back are pruned: at most maxDeadRows stay, the longest
// dead go first, and none outlives deadRowLifetime.
TEST(Coordinator, DeadRowsArePrunedByCountAndAge) {
    auto opts = fastOptions(1);
    opts.deadAfter = 60s;
    opts.maxDeadRows = 3;
    opts.deadRowLifetime = 400ms;
    Coordinator c(opts);
    std::vector<std::string> ids;
    for (int i = 0; i < 6; ++i) {
        lightbox::cluster::NodeCapabilities caps;
        caps.name = "gone-" + std::to_string(i);
        ids.push_back(c.registerNode(caps).nodeId);
        c.workStreamOpened(ids.back(), std::make_shared<RecordingSink>());
        c.workStreamClosed(ids.back());  // dead at once
    }
    // Over the cap at once; past the lifetime on the monitor's next poll after it (the bound
    // of the wait is only a failure's).
    const auto table = c.nodeTable();
    ASSERT_EQ(table.size(), 3u);
    EXPECT_EQ(table[0].id, ids[3]) << "the longest dead went first";
    auto rows = [&] { return c.nodeTable().size(); };
    for (int i = 0; i < 60000 && rows() > 0; ++i) std::this_thread::sleep_for(1ms);
    EXPECT_EQ(rows(), 0u) << "dead rows outlived their lifetime";
    EXPECT_EQ(c.stats().deadRowsPruned, 6u);
}

// A node row belongs to the caller that registered it: another connection or credential can
// neither heartbeat, open its stream nor send its tiles; the owner's stream is untouched.
TEST(Coordinator, ANodeIdIsBoundToItsCallersCredentialAndConnection) {
    auto opts = fastOptions(1);
    opts.deadAfter = 60s;
    Coordinator c(opts);
    const lightbox::cluster::Caller owner{"node-a", "ipv4:10.0.0.5:40001"};
    lightbox::cluster::NodeCapabilities caps;
    caps.name = "node-a";
    const auto id = c.registerNode(caps, owner).nodeId;
    auto sink = std::make_shared<RecordingSink>();
    c.workStreamOpened(id, sink, owner);
    for (const lightbox::cluster::Caller& other :
         {lightbox::cluster::Caller{"node-a", "ipv4:10.0.0.9:40002"},
          lightbox::cluster::Caller{"node-b", "ipv4:10.0.0.5:40001"}, lightbox::cluster::Caller{}}) {
        lightbox::cluster::Heartbeat hb;
        hb.nodeId = id;
        EXPECT_THROW(c.heartbeat(hb, other), lightbox::cluster::ForeignNodeError);
        auto thief = std::make_shared<RecordingSink>();
        EXPECT_THROW(c.workStreamOpened(id, thief, other), lightbox::cluster::ForeignNodeError);
        EXPECT_TRUE(thief->closed());
        RenderedTile t;
        t.nodeId = id;
        EXPECT_THROW(c.tileReceived(t, other), lightbox::cluster::ForeignNodeError);
    }
    EXPECT_FALSE(sink->closed()) << "the owner's stream was taken";
    EXPECT_EQ(c.stats().droppedForeign, 3u);
    const auto e1 = submitSmall(c);
    EXPECT_TRUE(sink->waitUntil([&](const auto& o) { return !o.empty() && o.back().order.scene.epoch == e1; }, 5s));
    lightbox::cluster::Heartbeat hb;
    hb.nodeId = id;
    EXPECT_NO_THROW(c.heartbeat(hb, owner));
    EXPECT_EQ(c.nodeTable()[0].credential, "node-a");
}
