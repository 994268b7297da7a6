/// @brief The coordinator's RPCs over loopback TLS against a recording CoordinatorService:
/// registration, work orders pushed from the server, tiles, heartbeats, a server that goes.
#include "TransportFixture.h"

#include "lightbox/transport/GrpcClients.h"
#include "lightbox/transport/GrpcServer.h"

#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

using namespace lightbox;
using namespace std::chrono_literals;

namespace {

/// Records what the transport hands it; knows the nodes it registered.
class RecordingCoordinator : public cluster::CoordinatorService {
public:
    cluster::Registration registerNode(const cluster::NodeCapabilities& caps,
                                       const cluster::Caller& caller) override {
        std::lock_guard lock(m);
        registered.push_back(caps);
        callers.push_back(caller);
        const std::string id = "node-" + std::to_string(registered.size());
        known[id] = true;
        return {id, std::chrono::milliseconds(175)};
    }
    void workStreamOpened(const std::string& nodeId, std::shared_ptr<cluster::WorkOrderSink> sink,
                          const cluster::Caller&) override {
        std::lock_guard lock(m);
        if (!known.count(nodeId)) throw cluster::TransportError("unknown node " + nodeId);
        sinks[nodeId] = std::move(sink);
        cv.notify_all();
    }
    void workStreamClosed(const std::string& nodeId) override {
        std::lock_guard lock(m);
        closed.push_back(nodeId);
        cv.notify_all();
    }
    void heartbeat(const cluster::Heartbeat& beat, const cluster::Caller&) override {
        std::lock_guard lock(m);
        if (!known.count(beat.nodeId)) throw cluster::TransportError("unknown node " + beat.nodeId);
        beats.push_back(beat);
    }
    void tileReceived(cluster::RenderedTile tile, const cluster::Caller&) override {
        std::lock_guard lock(m);
        tiles.push_back(std::move(tile));
        cv.notify_all();
    }
    std::shared_ptr<cluster::WorkOrderSink> waitSink(const std::string& id) {
        std::unique_lock lock(m);
        cv.wait_for(lock, 5s, [&] { return sinks.count(id) > 0; });
        return sinks.count(id) ? sinks[id] : nullptr;
    }
    bool waitTiles(std::size_t n) {
        std::unique_lock lock(m);
        return cv.wait_for(lock, 5s, [&] { return tiles.size() >= n; });
    }
    bool waitClosed(std::size_t n) {
        std::unique_lock lock(m);
        return cv.wait_for(lock, 5s, [&] { return closed.size() >= n; });
    }

    std::mutex m;
    std::condition_variable cv;
    std::vector<cluster::NodeCapabilities> registered;
    std::vector<cluster::Caller> callers;
    std::map<std::string, bool> known;
    std::map<std::string, std::shared_ptr<cluster::WorkOrderSink>> sinks;
    std::vector<std::string> closed;
    std::vector<cluster::Heartbeat> beats;
    std::vector<cluster::RenderedTile> tiles;
};

cluster::WorkOrder order(std::uint64_t epoch, std::vector<int> images) {
    cluster::WorkOrder o;
    o.scene.epoch = epoch;
    o.scene.datasetId = "ct";
    o.scene.displayJson = R"({"name":"holovizio-96","projectors":96})";
    o.scene.sceneJson = "{\"camera\":{\"distance\":650.5},\"note\":\"line\\nbreak \\u00e9\"}";
    o.images = std::move(images);
    return o;
}

void expectEqual(const cluster::WorkOrder& a, const cluster::WorkOrder& b) {
    EXPECT_EQ(a.scene.epoch, b.scene.epoch);
    EXPECT_EQ(a.scene.datasetId, b.scene.datasetId);
    EXPECT_EQ(a.scene.displayJson, b.scene.displayJson);
    EXPECT_EQ(a.scene.sceneJson, b.scene.sceneJson);
    EXPECT_EQ(a.images, b.images);
}

class CoordinatorTransportTest : public ::testing::Test {
protected:
    void SetUp() override {
        server_ =
            std::make_unique<transport::GrpcServer>(test::serverOptions(), nullptr, &service_);
    }
    transport::GrpcClientOptions options() const {
        auto o = test::clientOptions(server_->port());
        o.callTimeout = 2s;
        return o;
    }
    RecordingCoordinator service_;
    std::unique_ptr<transport::GrpcServer> server_;
};

}  // namespace

TEST_F(CoordinatorTransportTest, RegisterWorkOrdersTilesAndHeartbeatsRoundTrip) {
    transport::GrpcCoordinatorClient client(options());
    cluster::NodeCapabilities caps;
    caps.name = "render-07";
    caps.glVendor = "Mesa";
    caps.glRenderer = "llvmpipe (LLVM 15.0.6, 256 bits)";
    caps.glVersion = "4.5 (Core Profile) Mesa 22.3.6";
    caps.eglPlatform = "surfaceless";
    caps.hardwareGpu = false;
    caps.gpuPoolBudgetBytes = 3ull << 30;
    caps.hostMemoryBytes = 64ull << 30;
    caps.cpuThreads = 2;
    const auto reg = client.registerNode(caps);
    EXPECT_EQ(reg.nodeId, "node-1");
    EXPECT_EQ(reg.heartbeatInterval, 175ms);
    {
        std::lock_guard lock(service_.m);
        ASSERT_EQ(service_.registered.size(), 1u);
        const auto& got = service_.registered[0];
        EXPECT_EQ(got.name, caps.name);
        EXPECT_EQ(got.glVendor, caps.glVendor);
        EXPECT_EQ(got.glRenderer, caps.glRenderer);
        EXPECT_EQ(got.glVersion, caps.glVersion);
        EXPECT_EQ(got.eglPlatform, caps.eglPlatform);
        EXPECT_EQ(got.hardwareGpu, caps.hardwareGpu);
        EXPECT_EQ(got.gpuPoolBudgetBytes, caps.gpuPoolBudgetBytes);
        EXPECT_EQ(got.hostMemoryBytes, caps.hostMemoryBytes);
        EXPECT_EQ(got.cpuThreads, caps.cpuThreads);
    }

    client.openWorkStream(reg.nodeId);
    const auto sink = service_.waitSink(reg.nodeId);
    ASSERT_TRUE(sink);
    EXPECT_EQ(client.nextWorkOrder(50ms), std::nullopt);  // nothing pushed yet
    const auto first = order(7, {0, 1, 2, 3, 17, 95});
    const auto second = order(8, {4, 5});
    ASSERT_TRUE(sink->push(first));
    ASSERT_TRUE(sink->push(second));
    auto got = client.nextWorkOrder(5s);
    ASSERT_TRUE(got);
    expectEqual(*got, first);
    got = client.nextWorkOrder(5s);
    ASSERT_TRUE(got);
    expectEqual(*got, second);

    // Tiles: every field and every byte arrive.
    std::vector<cluster::RenderedTile> sent;
    for (int i = 0; i < 3; ++i) {
        cluster::RenderedTile t;
        t.nodeId = reg.nodeId;
        t.epoch = 8;
        t.image = 4 + i;
        t.width = 320;
        t.height = 240;
        t.format = i == 2 ? cluster::PixelFormat::Float32 : cluster::PixelFormat::Rgba8;
        t.pixels.resize(320 * 240 * 4);
        for (std::size_t p = 0; p < t.pixels.size(); ++p)
            t.pixels[p] = static_cast<std::byte>((p * 31 + i * 7) & 0xff);
        t.renderMs = 12.5 + i;
        client.sendTile(t);
        sent.push_back(std::move(t));
    }
    ASSERT_TRUE(service_.waitTiles(3));
    {
        std::lock_guard lock(service_.m);
        for (int i = 0; i < 3; ++i) {
            const auto& a = service_.tiles[i];
            const auto& b = sent[i];
            EXPECT_EQ(a.nodeId, b.nodeId);
            EXPECT_EQ(a.epoch, b.epoch);
            EXPECT_EQ(a.image, b.image);
            EXPECT_EQ(a.width, b.width);
            EXPECT_EQ(a.height, b.height);
            EXPECT_EQ(a.format, b.format);
            EXPECT_EQ(a.pixels, b.pixels);
            EXPECT_EQ(a.renderMs, b.renderMs);
        }
    }

    cluster::Heartbeat beat;
    beat.nodeId = reg.nodeId;
    beat.lastEpochDone = 8;
    beat.meanTileMs = 13.25;
    beat.residentBytes = 123456789;
    beat.residentBricks = 321;
    beat.busy = true;
    client.heartbeat(beat);
    {
        std::lock_guard lock(service_.m);
        ASSERT_EQ(service_.beats.size(), 1u);
        const auto& b = service_.beats[0];
        EXPECT_EQ(b.nodeId, beat.nodeId);
        EXPECT_EQ(b.lastEpochDone, beat.lastEpochDone);
        EXPECT_EQ(b.meanTileMs, beat.meanTileMs);
        EXPECT_EQ(b.residentBytes, beat.residentBytes);
        EXPECT_EQ(b.residentBricks, beat.residentBricks);
        EXPECT_EQ(b.busy, beat.busy);
    }

    // An unknown node: the heartbeat fails (NOT_FOUND) so the node knows to register again.
    beat.nodeId = "node-99";
    try {
        client.heartbeat(beat);
        ADD_FAILURE() << "heartbeat of an unknown node accepted";
    } catch (const cluster::TransportError& e) {
        EXPECT_NE(std::string(e.what()).find("NOT_FOUND"), std::string::npos) << e.what();
    }

    // The coordinator closes the stream (drain): the node sees the end after the last order.
    ASSERT_TRUE(sink->push(order(9, {1})));
    sink->close();
    EXPECT_FALSE(sink->push(order(10, {1})));
    got = client.nextWorkOrder(5s);
    ASSERT_TRUE(got);
    EXPECT_EQ(got->scene.epoch, 9u);
    EXPECT_THROW(client.nextWorkOrder(5s), cluster::StreamClosedError);  // on purpose: no retry
    ASSERT_TRUE(service_.waitClosed(1));
    EXPECT_EQ(service_.closed[0], reg.nodeId);
}

TEST_F(CoordinatorTransportTest, AWorkStreamForAnUnknownNodeEnds) {
    transport::GrpcCoordinatorClient client(options());
    client.openWorkStream("node-42");
    EXPECT_THROW(client.nextWorkOrder(5s), cluster::TransportError);
    EXPECT_THROW(transport::GrpcCoordinatorClient(options()).nextWorkOrder(10ms),
                 cluster::TransportError);  // never opened
}

TEST_F(CoordinatorTransportTest, AServerThatGoesAwayEndsStreamsAndCallsThenIsFoundAgain) {
    transport::GrpcCoordinatorClient client(options());
    const auto reg = client.registerNode({});
    client.openWorkStream(reg.nodeId);
    const auto sink = service_.waitSink(reg.nodeId);
    ASSERT_TRUE(sink);
    const int port = server_->port();
    server_.reset();
    EXPECT_FALSE(sink->push(order(1, {0})));  // the stream closed with the server
    // A server going away is a failure to recover from, not a close on purpose.
    try {
        client.nextWorkOrder(5s);
        ADD_FAILURE() << "no error after the server went away";
    } catch (const cluster::StreamClosedError& e) {
        ADD_FAILURE() << "server shutdown reported as a close on purpose: " << e.what();
    } catch (const cluster::TransportError&) {
    }
    EXPECT_THROW(client.heartbeat({reg.nodeId}), cluster::TransportError);
    EXPECT_THROW(client.registerNode({}), cluster::TransportError);
    cluster::RenderedTile tile;
    tile.nodeId = reg.nodeId;
    tile.pixels.resize(64);
    // The tile stream notices on the first or second write (a write may be buffered).
    bool threw = false;
    for (int i = 0; i < 3 && !threw; ++i) {
        try {
            client.sendTile(tile);
        } catch (const cluster::TransportError&) {
            threw = true;
        }
    }
    EXPECT_TRUE(threw);

    auto sopts = test::serverOptions();
    sopts.listenAddress = "127.0.0.1:" + std::to_string(port);
    server_ = std::make_unique<transport::GrpcServer>(sopts, nullptr, &service_);
    // Calls fail fast while the channel backs off (at most 2 s); a node retries like this.
    std::optional<cluster::Registration> again;
    for (int i = 0; i < 50 && !again; ++i) {
        try {
            again = client.registerNode({});
        } catch (const cluster::TransportError&) {
            std::this_thread::sleep_for(100ms);
        }
    }
    ASSERT_TRUE(again);
    EXPECT_EQ(again->nodeId, "node-2");
    client.openWorkStream(again->nodeId);
    const auto sink2 = service_.waitSink(again->nodeId);
    ASSERT_TRUE(sink2);
    ASSERT_TRUE(sink2->push(order(5, {3})));
    const auto got = client.nextWorkOrder(5s);
    ASSERT_TRUE(got);
    EXPECT_EQ(got->scene.epoch, 5u);
    client.sendTile(tile);
    EXPECT_TRUE(service_.waitTiles(1));
}

TEST_F(CoordinatorTransportTest, AReopenedStreamIsNotReportedClosedByItsPredecessor) {
    std::string id;
    std::shared_ptr<cluster::WorkOrderSink> first, second;
    {
        transport::GrpcCoordinatorClient client(options());
        id = client.registerNode({}).nodeId;
        client.openWorkStream(id);
        first = service_.waitSink(id);
        ASSERT_TRUE(first);
        {
            std::lock_guard lock(service_.m);
            service_.sinks.erase(id);
        }
        client.openWorkStream(id);  // cancels the first stream, opens a second
        second = service_.waitSink(id);
        ASSERT_TRUE(second);
        ASSERT_NE(first, second);
        // The first stream's handler ends (its sink closes) without reporting the node closed.
        for (int i = 0; i < 500 && first->push(order(1, {0})); ++i)
            std::this_thread::sleep_for(10ms);
        EXPECT_FALSE(first->push(order(1, {0})));
        ASSERT_TRUE(second->push(order(2, {1})));
        const auto got = client.nextWorkOrder(5s);
        ASSERT_TRUE(got);
        EXPECT_EQ(got->scene.epoch, 2u);  // the first stream's orders went nowhere
    }
    // The client is gone: now the node's (second) stream reports closed, once.
    ASSERT_TRUE(service_.waitClosed(1));
    std::lock_guard lock(service_.m);
    EXPECT_EQ(service_.closed, std::vector<std::string>{id});
}
