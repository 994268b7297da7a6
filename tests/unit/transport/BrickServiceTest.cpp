/// @brief The brick service over loopback TLS: catalog, blobs byte for byte, a remote store
/// that decodes like the file, concurrency, priorities, cancellation, a server that goes away.
#include "TransportFixture.h"

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/bricks/BrickLibrary.h"
#include "lightbox/transport/GrpcClients.h"
#include "lightbox/transport/GrpcServer.h"
#include "lightbox/transport/RemoteStore.h"

#include <algorithm>
#include <condition_variable>
#include <random>
#include <set>
#include <thread>

using namespace lightbox;
namespace fs = std::filesystem;
using cluster::BlobKey;

namespace {

std::vector<std::byte> bytesOf(std::span<const std::byte> s) {
    return {s.begin(), s.end()};
}

/// Every (node, channel) the store has, stored or constant.
std::vector<BlobKey> presentKeys(const brick::BrickStoreReader& r) {
    std::vector<BlobKey> keys;
    for (std::uint32_t n = 0; n < r.nodes().size(); ++n)
        for (std::uint8_t c = 0; c < brick::kChannelCount; ++c)
            if (r.nodes()[n].channels[c].codec != brick::Codec::Absent) keys.push_back({n, c});
    return keys;
}

/// The keys with stored bytes (not constant).
std::vector<BlobKey> storedKeys(const brick::BrickStoreReader& r) {
    std::vector<BlobKey> keys;
    for (const auto& k : presentKeys(r))
        if (!r.storedBytes(k.node, static_cast<brick::Channel>(k.channel)).empty())
            keys.push_back(k);
    return keys;
}

class BrickServiceTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = new fs::path(test::scratchDir("brickservice"));
        test::buildStore(*dir_, "ct");
    }
    static void TearDownTestSuite() {
        fs::remove_all(*dir_);
        delete dir_;
    }
    void SetUp() override {
        library_ = std::make_unique<bricks::BrickLibrary>(*dir_, 256 << 10);
        server_ =
            std::make_unique<transport::GrpcServer>(test::serverOptions(), library_.get(), nullptr);
        reader_ = std::make_unique<brick::BrickStoreReader>(*dir_ / "ct.lbx");
    }
    static fs::path* dir_;
    std::unique_ptr<bricks::BrickLibrary> library_;
    std::unique_ptr<transport::GrpcServer> server_;
    std::unique_ptr<brick::BrickStoreReader> reader_;
};
fs::path* BrickServiceTest::dir_ = nullptr;

}  // namespace

TEST_F(BrickServiceTest, CatalogMatchesTheLibraryAndTheFile) {
    transport::GrpcBrickClient client(test::clientOptions(server_->port()));
    const auto list = client.listDatasets();
    ASSERT_EQ(list.size(), 1u);
    EXPECT_EQ(list[0].id, "ct");
    EXPECT_EQ(list[0].dims, reader_->metadata().geometry.dims);
    EXPECT_EQ(list[0].spacing, reader_->metadata().geometry.spacing);
    EXPECT_EQ(list[0].levels, reader_->layout().levelCount());
    EXPECT_EQ(list[0].storedBytes, fs::file_size(*dir_ / "ct.lbx"));
    EXPECT_EQ(list[0].status, "ok");
    EXPECT_EQ(nlohmann::json::parse(client.metadataJson("ct")), brick::toJson(reader_->metadata()));
    EXPECT_EQ(client.skeleton("ct"), reader_->skeleton());
    EXPECT_THROW(client.skeleton("nope"), cluster::NotFoundError);
    EXPECT_THROW(client.metadataJson("nope"), cluster::NotFoundError);

    // A store copied in later appears on a rescan.
    fs::copy_file(*dir_ / "ct.lbx", *dir_ / "ct2.lbx");
    EXPECT_EQ(client.listDatasets(true).size(), 2u);
    fs::remove(*dir_ / "ct2.lbx");
    EXPECT_EQ(client.listDatasets(true).size(), 1u);
}

TEST_F(BrickServiceTest, BlobsEqualTheFilesStoredBytes) {
    transport::GrpcBrickClient client(test::clientOptions(server_->port()));
    const auto keys = presentKeys(*reader_);
    std::size_t zstd = 0;
    for (const auto& k : keys) {
        EXPECT_EQ(client.fetch("ct", k),
                  bytesOf(reader_->storedBytes(k.node, static_cast<brick::Channel>(k.channel))))
            << "node " << k.node << " channel " << int(k.channel);
        zstd += reader_->nodes()[k.node].channels[k.channel].codec == brick::Codec::Zstd;
    }
    EXPECT_GT(zstd, 10u);  // compressed blobs travel as stored, not decoded
    EXPECT_THROW(client.fetch("ct", {static_cast<std::uint32_t>(reader_->nodes().size()), 0}),
                 cluster::NotFoundError);
    EXPECT_THROW(client.fetch("nope", {0, 0}), cluster::NotFoundError);
    // Prefetched keys arrive and are taken like demanded ones.
    std::vector<BlobKey> some(keys.begin(), keys.begin() + 10);
    client.request("ct", some, 3);
    for (const auto& k : some)
        EXPECT_EQ(client.fetch("ct", k),
                  bytesOf(reader_->storedBytes(k.node, static_cast<brick::Channel>(k.channel))));
}

TEST_F(BrickServiceTest, RemoteStoreDecodesEveryBrickLikeTheFile) {
    transport::GrpcBrickClient client(test::clientOptions(server_->port()));
    const auto remote = transport::makeRemoteStore(client, "ct");
    ASSERT_TRUE(remote->isRemote());
    ASSERT_EQ(remote->nodes().size(), reader_->nodes().size());
    const auto keys = presentKeys(*reader_);
    // The node's decode workers call the fetcher concurrently.
    std::atomic<std::size_t> next{0};
    std::atomic<int> wrong{0};
    std::vector<std::thread> workers;
    for (int t = 0; t < 4; ++t)
        workers.emplace_back([&] {
            for (std::size_t i; (i = next++) < keys.size();) {
                const auto c = static_cast<brick::Channel>(keys[i].channel);
                if (remote->decode(keys[i].node, c) != reader_->decode(keys[i].node, c)) ++wrong;
            }
        });
    for (auto& w : workers) w.join();
    EXPECT_EQ(wrong.load(), 0);
    EXPECT_EQ(remote->refetchedBlobs(), 0u);
    EXPECT_GT(server_->stats().blobsSent, 0u);
}

TEST_F(BrickServiceTest, SixteenConcurrentClientsGetCorrectBlobs) {
    const auto keys = presentKeys(*reader_);
    std::atomic<int> wrong{0}, failed{0};
    std::vector<std::thread> threads;
    // 12 clients of their own, and 4 threads sharing one client's stream.
    transport::GrpcBrickClient shared(test::clientOptions(server_->port()));
    for (int t = 0; t < 16; ++t)
        threads.emplace_back([&, t] {
            try {
                std::unique_ptr<transport::GrpcBrickClient> own;
                if (t < 12)
                    own = std::make_unique<transport::GrpcBrickClient>(
                        test::clientOptions(server_->port()));
                cluster::BrickClient& client = own ? *own : shared;
                auto order = keys;
                std::shuffle(order.begin(), order.end(), std::mt19937(t));
                for (const auto& k : order)
                    if (client.fetch("ct", k) !=
                        bytesOf(
                            reader_->storedBytes(k.node, static_cast<brick::Channel>(k.channel))))
                        ++wrong;
            } catch (const std::exception& e) {
                ADD_FAILURE() << e.what();
                ++failed;
            }
        });
    for (auto& t : threads) t.join();
    EXPECT_EQ(wrong.load(), 0);
    EXPECT_EQ(failed.load(), 0);
    EXPECT_GE(server_->stats().blobsSent, 12 * keys.size());
}

namespace {

/// A catalog that records the order blobs are served in and holds the first one until
/// released, so the test can queue requests behind it.
class GatedCatalog : public cluster::BrickCatalog {
public:
    explicit GatedCatalog(cluster::BrickCatalog& inner) : inner_(inner) {}
    std::vector<cluster::DatasetInfo> list(bool r) override { return inner_.list(r); }
    std::string metadataJson(const std::string& id) override { return inner_.metadataJson(id); }
    std::vector<std::byte> skeleton(const std::string& id) override { return inner_.skeleton(id); }
    cluster::SharedBlob storedBytes(const std::string& id, BlobKey key) override {
        std::unique_lock lock(m_);
        served_.push_back(key);
        if (served_.size() == 1) {
            cv_.notify_all();
            cv_.wait(lock, [&] { return open_; });
        }
        lock.unlock();
        return inner_.storedBytes(id, key);
    }
    void waitHeld() {
        std::unique_lock lock(m_);
        cv_.wait(lock, [&] { return !served_.empty(); });
    }
    void release() {
        std::lock_guard lock(m_);
        open_ = true;
        cv_.notify_all();
    }
    std::vector<BlobKey> served() {
        std::lock_guard lock(m_);
        return served_;
    }

private:
    cluster::BrickCatalog& inner_;
    std::mutex m_;
    std::condition_variable cv_;
    std::vector<BlobKey> served_;
    bool open_ = false;
};

}  // namespace

TEST_F(BrickServiceTest, HigherPriorityGoesFirstAndCancelledKeysAreNeverSent) {
    GatedCatalog gated(*library_);
    auto options = test::serverOptions();
    transport::GrpcServer server(options, &gated, nullptr);
    transport::GrpcBrickClient client(test::clientOptions(server.port()));
    const auto keys = presentKeys(*reader_);
    ASSERT_GE(keys.size(), 20u);
    const std::vector<BlobKey> low(keys.begin(), keys.begin() + 10);
    const std::vector<BlobKey> high(keys.begin() + 10, keys.begin() + 15);
    const std::vector<BlobKey> dropped(keys.begin() + 5, keys.begin() + 8);

    client.request("ct", low, 0);
    gated.waitHeld();  // low[0] is being served; the rest of `low` is queued
    client.request("ct", high, 5);
    client.cancel("ct", dropped);
    for (int i = 0; i < 500 && server.stats().brickRequests < 3; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_EQ(server.stats().brickRequests, 3u);
    gated.release();

    // Expected order: the held key, then every high one, then the low ones not cancelled.
    std::vector<BlobKey> expect{low[0]};
    expect.insert(expect.end(), high.begin(), high.end());
    for (std::size_t i = 1; i < low.size(); ++i)
        if (i < 5 || i >= 8) expect.push_back(low[i]);
    for (const auto& k : expect)
        EXPECT_EQ(client.fetch("ct", k),
                  bytesOf(reader_->storedBytes(k.node, static_cast<brick::Channel>(k.channel))));
    EXPECT_EQ(gated.served(), expect);
    EXPECT_EQ(server.stats().blobsCancelled, dropped.size());
    // The counter moves after each write returns, maybe after the client has the blob.
    for (int i = 0; i < 500 && server.stats().blobsSent < expect.size(); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    EXPECT_EQ(server.stats().blobsSent, expect.size());
}

TEST_F(BrickServiceTest, AServerThatGoesAwayMakesCallsThrowAndARestartedOneIsFound) {
    auto copts = test::clientOptions(server_->port());
    copts.callTimeout = std::chrono::milliseconds(1500);
    transport::GrpcBrickClient client(copts);
    const auto keys = storedKeys(*reader_);
    ASSERT_EQ(
        client.fetch("ct", keys[0]),
        bytesOf(reader_->storedBytes(keys[0].node, static_cast<brick::Channel>(keys[0].channel))));
    const int port = server_->port();
    server_.reset();
    EXPECT_THROW(client.listDatasets(), cluster::TransportError);
    EXPECT_THROW(client.fetch("ct", keys[1]), cluster::TransportError);
    EXPECT_THROW(client.skeleton("ct"), cluster::TransportError);

    auto sopts = test::serverOptions();
    sopts.listenAddress = "127.0.0.1:" + std::to_string(port);
    server_ = std::make_unique<transport::GrpcServer>(sopts, library_.get(), nullptr);
    // The blob stream waits for the server to be back (backoff at most 2 s); a fetch that
    // started while the channel was still backing off may fail, and the node asks again.
    std::vector<std::byte> blob;
    for (int i = 0; i < 5 && blob.empty(); ++i) {
        try {
            blob = client.fetch("ct", keys[1]);
        } catch (const cluster::TransportError&) {
        }
    }
    EXPECT_NO_THROW(client.listDatasets());
    EXPECT_EQ(blob, bytesOf(reader_->storedBytes(keys[1].node,
                                                 static_cast<brick::Channel>(keys[1].channel))));
}

namespace {

/// Serves every blob corrupted (one byte flipped) the first time it is asked for.
class CorruptingCatalog : public cluster::BrickCatalog {
public:
    explicit CorruptingCatalog(cluster::BrickCatalog& inner) : inner_(inner) {}
    std::vector<cluster::DatasetInfo> list(bool r) override { return inner_.list(r); }
    std::string metadataJson(const std::string& id) override { return inner_.metadataJson(id); }
    std::vector<std::byte> skeleton(const std::string& id) override { return inner_.skeleton(id); }
    cluster::SharedBlob storedBytes(const std::string& id, BlobKey key) override {
        auto blob = inner_.storedBytes(id, key);
        std::lock_guard lock(m_);
        if (!seen_.insert({key.node, key.channel}).second || blob->empty()) return blob;
        auto bad = std::make_shared<std::vector<std::byte>>(*blob);
        (*bad)[bad->size() / 2] ^= std::byte{0x5a};
        ++corrupted;
        return bad;
    }
    std::atomic<int> corrupted{0};

private:
    cluster::BrickCatalog& inner_;
    std::mutex m_;
    std::set<std::pair<std::uint32_t, std::uint8_t>> seen_;
};

}  // namespace

TEST_F(BrickServiceTest, ACorruptedBlobIsRefetchedAndNeverDecoded) {
    CorruptingCatalog corrupting(*library_);
    transport::GrpcServer server(test::serverOptions(), &corrupting, nullptr);
    transport::GrpcBrickClient client(test::clientOptions(server.port()));
    const auto remote = transport::makeRemoteStore(client, "ct");
    const auto keys = storedKeys(*reader_);
    for (const auto& k : keys) {
        const auto c = static_cast<brick::Channel>(k.channel);
        ASSERT_EQ(remote->decode(k.node, c), reader_->decode(k.node, c));
    }
    EXPECT_EQ(corrupting.corrupted.load(), static_cast<int>(keys.size()));
    EXPECT_EQ(remote->refetchedBlobs(), keys.size());
}

TEST_F(BrickServiceTest, CancelledPrefetchesAreAskedForAgainWhenFetched) {
    transport::GrpcBrickClient client(test::clientOptions(server_->port()));
    const auto keys = storedKeys(*reader_);
    const std::vector<BlobKey> some(keys.begin(), keys.begin() + 8);
    client.request("ct", some, 1);
    client.cancel("ct", some);  // whatever arrived is dropped, whatever did not is not sent
    for (const auto& k : some)
        EXPECT_EQ(client.fetch("ct", k),
                  bytesOf(reader_->storedBytes(k.node, static_cast<brick::Channel>(k.channel))));
}
