/// @brief The transport's bounds, against a real server over loopback TLS: messages larger than
/// the largest real one are refused before any handler, and a client that floods a stream or
/// stops draining one cannot grow the server's queues past their bounds.
#include "TransportFixture.h"

#include "lightbox/bricks/BrickLibrary.h"
#include "lightbox/transport/GrpcClients.h"
#include "lightbox/transport/GrpcServer.h"

#include "lightbox/bricks/v1/bricks.grpc.pb.h"
#include "lightbox/coordinator/v1/coordinator.grpc.pb.h"

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

using namespace lightbox;
namespace fs = std::filesystem;

namespace {

/// Counts tiles; keeps the work-order sink a node opens.
class SinkKeepingCoordinator : public cluster::CoordinatorService {
public:
    cluster::Registration registerNode(const cluster::NodeCapabilities&,
                                       const cluster::Caller&) override {
        return {"node-1", std::chrono::milliseconds(250)};
    }
    void workStreamOpened(const std::string&, std::shared_ptr<cluster::WorkOrderSink> s,
                          const cluster::Caller&) override {
        std::lock_guard lock(m);
        sink = std::move(s);
        cv.notify_all();
    }
    void workStreamClosed(const std::string&) override {}
    void heartbeat(const cluster::Heartbeat&, const cluster::Caller&) override {}
    void tileReceived(cluster::RenderedTile, const cluster::Caller&) override { ++tiles; }
    std::shared_ptr<cluster::WorkOrderSink> waitSink() {
        std::unique_lock lock(m);
        cv.wait(lock, [&] { return sink != nullptr; });
        return sink;
    }
    std::atomic<int> tiles{0};
    std::mutex m;
    std::condition_variable cv;
    std::shared_ptr<cluster::WorkOrderSink> sink;
};

/// Holds every blob request until released, so that nothing drains the server's queue.
class HeldCatalog : public cluster::BrickCatalog {
public:
    explicit HeldCatalog(cluster::BrickCatalog& inner) : inner_(inner) {}
    std::vector<cluster::DatasetInfo> list(bool r) override { return inner_.list(r); }
    std::string metadataJson(const std::string& id) override { return inner_.metadataJson(id); }
    std::vector<std::byte> skeleton(const std::string& id) override { return inner_.skeleton(id); }
    cluster::SharedBlob storedBytes(const std::string& id, cluster::BlobKey key) override {
        std::unique_lock lock(m_);
        cv_.wait(lock, [&] { return open_; });
        lock.unlock();
        return inner_.storedBytes(id, key);
    }
    void release() {
        std::lock_guard lock(m_);
        open_ = true;
        cv_.notify_all();
    }

private:
    cluster::BrickCatalog& inner_;
    std::mutex m_;
    std::condition_variable cv_;
    bool open_ = false;
};

/// A channel that would send messages of any size: the server alone must refuse them.
std::shared_ptr<grpc::Channel> unboundedChannel(int port) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = test::readFile(test::credentials().ca());
    grpc::ChannelArguments args;
    args.SetMaxSendMessageSize(-1);
    args.SetMaxReceiveMessageSize(-1);
    return grpc::CreateCustomChannel("localhost:" + std::to_string(port), grpc::SslCredentials(ssl),
                                     args);
}

std::string bearer() {
    std::string t = test::readFile(test::credentials().token());
    while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();
    return "Bearer " + t;
}

class TransportLimits : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = new fs::path(test::scratchDir("limits"));
        test::buildStore(*dir_, "ct", {20, 20, 20});
    }
    static void TearDownTestSuite() {
        fs::remove_all(*dir_);
        delete dir_;
    }
    void SetUp() override { library_ = std::make_unique<bricks::BrickLibrary>(*dir_, 1 << 20); }
    static fs::path* dir_;
    std::unique_ptr<bricks::BrickLibrary> library_;
};
fs::path* TransportLimits::dir_ = nullptr;

}  // namespace

TEST_F(TransportLimits, TheBoundsAreTheLargestRealMessages) {
    // A tile of the largest display image, and a skeleton of the largest store, must pass.
    EXPECT_GE(transport::kMaxTileMessageBytes, transport::kMaxTileImagePixels * 4);
    EXPECT_GE(transport::kMaxSkeletonMessageBytes,
              sizeof(brick::FileHeader) + brick::kMaxNodeCount * sizeof(brick::NodeRecord) +
                  brick::kMaxMetadataBytes);
    // A brick batch (1 MiB, then one more blob of at most a raw 64^3 gradient brick) too.
    EXPECT_GE(transport::kMaxSkeletonMessageBytes, (1u << 20) + transport::kMaxBlobBytes);
    EXPECT_LT(transport::kMaxTileMessageBytes, std::size_t{64} << 20);
    // 2^20 node records of 240 bytes and 16 MiB of metadata, and an envelope.
    EXPECT_LT(transport::kMaxSkeletonMessageBytes, std::size_t{257} << 20);
}

TEST_F(TransportLimits, ATileLargerThanTheLargestImageIsRefusedBeforeTheService) {
    SinkKeepingCoordinator coordinator;
    transport::GrpcServer server(test::serverOptions(), nullptr, &coordinator);
    auto stub = coordinator::v1::Coordinator::NewStub(unboundedChannel(server.port()));
    const auto send = [&](std::size_t pixelBytes) {
        grpc::ClientContext ctx;
        ctx.AddMetadata("authorization", bearer());
        coordinator::v1::TilesAck ack;
        auto writer = stub->SendTiles(&ctx, &ack);
        coordinator::v1::RenderedTile tile;
        tile.set_node_id("node-1");
        tile.set_pixels(std::string(pixelBytes, '\x7f'));
        writer->Write(tile);
        writer->WritesDone();
        return writer->Finish();
    };
    // The largest real tile (a 3840 x 2160 image) passes.
    const grpc::Status fits = send(transport::kMaxTileImagePixels * 4);
    EXPECT_TRUE(fits.ok()) << fits.error_message();
    EXPECT_EQ(coordinator.tiles.load(), 1);
    // One byte past the bound is refused by gRPC itself: the service never sees it.
    const grpc::Status big = send(transport::kMaxTileMessageBytes + 1);
    EXPECT_EQ(big.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << big.error_message();
    EXPECT_EQ(coordinator.tiles.load(), 1);
}

TEST_F(TransportLimits, AClientRefusesAServerMessagePastItsBound) {
    transport::GrpcServer server(test::serverOptions(), library_.get(), nullptr);
    auto options = test::clientOptions(server.port());
    transport::GrpcBrickClient normal(options);
    const auto skeleton = normal.skeleton("ct");
    ASSERT_GT(skeleton.size(), 1000u);
    options.maxReceiveMessageBytes = skeleton.size() / 2;
    transport::GrpcBrickClient small(options);
    try {
        small.skeleton("ct");
        FAIL() << "a skeleton past the client's bound was taken";
    } catch (const cluster::TransportError& e) {
        EXPECT_NE(std::string(e.what()).find("RESOURCE_EXHAUSTED"), std::string::npos) << e.what();
    }
}

TEST_F(TransportLimits, AFloodOfBlobRequestsEndsTheStreamAtTheQueueBound) {
    HeldCatalog held(*library_);
    transport::GrpcServer server(test::serverOptions(), &held, nullptr);
    auto stub = bricks::v1::Bricks::NewStub(unboundedChannel(server.port()));
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", bearer());
    auto stream = stub->Fetch(&ctx);
    // The refusal is the stream's end; the held blob is let go once the server has refused, so
    // that its handler can return (and a write blocked on the unread stream with it).
    std::thread releaser([&] {
        while (server.stats().streamsOverBound == 0) std::this_thread::yield();
        held.release();
    });
    // Three times the bound, in five messages of 40000 distinct keys, while nothing is served.
    const std::uint32_t perMessage = 40000;
    std::uint32_t sent = 0;
    for (int m = 0; m < 5; ++m) {
        bricks::v1::ClientMessage msg;
        auto* f = msg.mutable_fetch();
        f->set_dataset("ct");
        f->set_priority(1);
        for (std::uint32_t i = 0; i < perMessage; ++i) {
            auto* k = f->add_keys();
            k->set_node(sent + i);
            k->set_channel(0);
        }
        if (!stream->Write(msg)) break;  // the server may end the stream before all are sent
        sent += perMessage;
    }
    stream->WritesDone();
    bricks::v1::BlobBatch batch;
    std::uint64_t answered = 0;
    while (stream->Read(&batch)) answered += static_cast<std::uint64_t>(batch.blobs_size());
    const grpc::Status status = stream->Finish();
    releaser.join();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << status.error_message();
    EXPECT_NE(status.error_message().find(std::to_string(transport::kMaxQueuedBlobKeys)),
              std::string::npos)
        << status.error_message();
    const auto stats = server.stats();
    EXPECT_EQ(stats.streamsOverBound, 1u);
    EXPECT_LE(stats.queuedKeysPeak, transport::kMaxQueuedBlobKeys);
    EXPECT_GE(stats.queuedKeysPeak, transport::kMaxQueuedBlobKeys - 1) << "it filled up first";
    EXPECT_LE(answered, 1u) << "at most the blob held when the flood arrived";
}

TEST_F(TransportLimits, ANodeThatTakesNoWorkIsCutOffAtTheQueueBound) {
    SinkKeepingCoordinator coordinator;
    transport::GrpcServer server(test::serverOptions(), nullptr, &coordinator);
    auto stub = coordinator::v1::Coordinator::NewStub(unboundedChannel(server.port()));
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", bearer());
    coordinator::v1::WorkStreamRequest req;
    req.set_node_id("node-1");
    auto reader = stub->WorkStream(&ctx, req);  // opened, never read
    const auto sink = coordinator.waitSink();
    // Orders of 256 KiB: flow control stops the writes after a few, then the queue fills.
    cluster::WorkOrder order;
    order.scene.datasetId = "ct";
    order.scene.sceneJson = std::string(256 << 10, ' ');
    order.images = {0};
    std::size_t accepted = 0;
    const std::size_t tries = 4 * transport::kMaxQueuedWorkOrders;
    while (accepted < tries && sink->push(order)) ++accepted;
    EXPECT_LT(accepted, tries) << "the server queued every order";
    EXPECT_FALSE(sink->push(order)) << "the sink stays closed";
    const auto stats = server.stats();
    EXPECT_LE(stats.workOrdersQueuedPeak, transport::kMaxQueuedWorkOrders);
    EXPECT_EQ(stats.workOrdersQueuedPeak, transport::kMaxQueuedWorkOrders);
    ctx.TryCancel();
    coordinator::v1::WorkOrder msg;
    while (reader->Read(&msg)) {
    }
    reader->Finish();
}
