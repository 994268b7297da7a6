/// @brief BrickLibrary against the store files it serves: listing, errors, blobs, LRU bound.
#include "TransportFixture.h"

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/bricks/BrickLibrary.h"

#include <algorithm>
#include <list>
#include <random>
#include <thread>

using namespace lightbox;
namespace fs = std::filesystem;

namespace {

class BrickLibraryTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = new fs::path(test::scratchDir("bricklibrary"));
        test::buildStore(*dir_, "alpha");
        test::buildStore(*dir_, "beta", {40, 33, 20});
        // A store that fails to open: random bytes behind the right extension.
        std::string junk(9000, '\0');
        std::mt19937 rng(3);
        for (auto& c : junk) c = static_cast<char>(rng());
        test::writeText(*dir_ / "broken.lbx", junk);
        test::writeText(*dir_ / "notes.txt", "not a store");
    }
    static void TearDownTestSuite() {
        fs::remove_all(*dir_);
        delete dir_;
    }
    static fs::path* dir_;
};
fs::path* BrickLibraryTest::dir_ = nullptr;

/// Every (node, channel) of a store with stored bytes.
std::vector<cluster::BlobKey> storedKeys(const brick::BrickStoreReader& r) {
    std::vector<cluster::BlobKey> keys;
    for (std::uint32_t n = 0; n < r.nodes().size(); ++n)
        for (std::uint8_t c = 0; c < brick::kChannelCount; ++c) {
            const auto codec = r.nodes()[n].channels[c].codec;
            if (codec == brick::Codec::Raw || codec == brick::Codec::Zstd) keys.push_back({n, c});
        }
    return keys;
}

std::vector<std::byte> bytesOf(std::span<const std::byte> s) {
    return {s.begin(), s.end()};
}

}  // namespace

TEST_F(BrickLibraryTest, ListsStoresWithTheirGeometryAndACorruptOneAsAnError) {
    bricks::BrickLibrary lib(*dir_, 1 << 20);
    const auto list = lib.list(false);
    ASSERT_EQ(list.size(), 3u);  // notes.txt is not a store
    EXPECT_EQ(list[0].id, "alpha");
    EXPECT_EQ(list[1].id, "beta");
    EXPECT_EQ(list[2].id, "broken");
    for (int i = 0; i < 2; ++i) {
        brick::BrickStoreReader r(*dir_ / (list[i].id + ".lbx"));
        EXPECT_EQ(list[i].status, "ok");
        EXPECT_EQ(list[i].dims, r.metadata().geometry.dims);
        EXPECT_EQ(list[i].spacing, r.metadata().geometry.spacing);
        EXPECT_EQ(list[i].scalarType, "int16");
        EXPECT_EQ(list[i].levels, r.layout().levelCount());
        EXPECT_EQ(list[i].storedBytes, fs::file_size(*dir_ / (list[i].id + ".lbx")));
    }
    EXPECT_EQ(list[0].dims, (brick::Index3{70, 45, 38}));
    EXPECT_EQ(list[2].status.rfind("error: ", 0), 0u) << list[2].status;
    EXPECT_EQ(list[2].status.find('\n'), std::string::npos);
    EXPECT_THROW(lib.skeleton("broken"), cluster::NotFoundError);
    EXPECT_THROW(lib.storedBytes("broken", {0, 0}), cluster::NotFoundError);
    EXPECT_THROW(lib.metadataJson("missing"), cluster::NotFoundError);
}

TEST_F(BrickLibraryTest, ServesTheFilesMetadataSkeletonAndStoredBytes) {
    bricks::BrickLibrary lib(*dir_, 1 << 20);
    brick::BrickStoreReader r(*dir_ / "alpha.lbx");
    EXPECT_EQ(nlohmann::json::parse(lib.metadataJson("alpha")), brick::toJson(r.metadata()));
    EXPECT_EQ(lib.skeleton("alpha"), r.skeleton());
    for (std::uint32_t n = 0; n < r.nodes().size(); ++n)
        for (std::uint8_t c = 0; c < brick::kChannelCount; ++c) {
            if (r.nodes()[n].channels[c].codec == brick::Codec::Absent) continue;
            EXPECT_EQ(*lib.storedBytes("alpha", {n, c}),
                      bytesOf(r.storedBytes(n, static_cast<brick::Channel>(c))))
                << "node " << n << " channel " << int(c);
        }
    EXPECT_THROW(lib.storedBytes("alpha", {static_cast<std::uint32_t>(r.nodes().size()), 0}),
                 cluster::NotFoundError);
    EXPECT_THROW(lib.storedBytes("alpha", {0, 7}), cluster::NotFoundError);
}

TEST_F(BrickLibraryTest, CacheFollowsAReferenceLruAndStaysWithinItsBound) {
    brick::BrickStoreReader r(*dir_ / "alpha.lbx");
    const auto keys = storedKeys(r);
    ASSERT_GE(keys.size(), 20u);
    std::uint64_t total = 0;
    for (const auto& k : keys) total += r.nodes()[k.node].channels[k.channel].storedSize;
    const std::uint64_t limit = total / 4;  // room for about a quarter of the blobs
    bricks::BrickLibrary lib(*dir_, limit);

    // Reference: a list of (key index, size), most recent first, evicting from the back.
    std::list<std::pair<std::size_t, std::uint64_t>> ref;
    std::uint64_t refBytes = 0, refHits = 0, refMisses = 0;
    std::mt19937 rng(11);
    // Skewed accesses (hot keys first in the list) so both hits and evictions happen.
    std::geometric_distribution<std::size_t> pick(0.08);
    for (int i = 0; i < 2000; ++i) {
        const std::size_t k = std::min(pick(rng), keys.size() - 1);
        const std::uint64_t size = r.nodes()[keys[k].node].channels[keys[k].channel].storedSize;
        const auto it = std::find_if(ref.begin(), ref.end(), [&](auto& e) { return e.first == k; });
        if (it != ref.end()) {
            ++refHits;
            ref.splice(ref.begin(), ref, it);
        } else {
            ++refMisses;
            if (size <= limit) {
                while (!ref.empty() && refBytes + size > limit) {
                    refBytes -= ref.back().second;
                    ref.pop_back();
                }
                ref.emplace_front(k, size);
                refBytes += size;
            }
        }
        const auto blob = lib.storedBytes("alpha", keys[k]);
        ASSERT_EQ(*blob, bytesOf(r.storedBytes(keys[k].node,
                                               static_cast<brick::Channel>(keys[k].channel))));
        const auto s = lib.cacheStats();
        ASSERT_LE(s.bytes, limit);
        ASSERT_EQ(s.bytes, refBytes) << "access " << i;
        ASSERT_EQ(s.hits, refHits);
        ASSERT_EQ(s.misses, refMisses);
    }
    EXPECT_GT(refHits, 100u);
    EXPECT_GT(lib.cacheStats().evictions, 10u);
}

TEST_F(BrickLibraryTest, ConcurrentReadersGetTheFilesBytes) {
    brick::BrickStoreReader r(*dir_ / "alpha.lbx");
    const auto keys = storedKeys(r);
    bricks::BrickLibrary lib(*dir_, 64 << 10);  // small: many evictions under contention
    std::atomic<int> wrong{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 8; ++t)
        threads.emplace_back([&, t] {
            std::mt19937 rng(t);
            for (int i = 0; i < 400; ++i) {
                const auto& k = keys[rng() % keys.size()];
                const auto blob = lib.storedBytes("alpha", k);
                if (*blob != bytesOf(r.storedBytes(k.node, static_cast<brick::Channel>(k.channel))))
                    ++wrong;
            }
        });
    for (auto& t : threads) t.join();
    EXPECT_EQ(wrong.load(), 0);
    EXPECT_LE(lib.cacheStats().bytes, 64u << 10);
}

TEST_F(BrickLibraryTest, RescanFindsNewStoresAndForgetsRemovedOnes) {
    const auto dir = test::scratchDir("bricklibrary-rescan");
    test::buildStore(dir, "first", {20, 20, 20});
    bricks::BrickLibrary lib(dir, 1 << 20);
    ASSERT_EQ(lib.list(false).size(), 1u);
    test::buildStore(dir, "second", {20, 20, 20});
    EXPECT_EQ(lib.list(false).size(), 1u);  // not until asked
    const auto list = lib.list(true);
    ASSERT_EQ(list.size(), 2u);
    EXPECT_EQ(list[1].id, "second");
    EXPECT_EQ(list[1].status, "ok");
    const auto skeleton = lib.skeleton("first");
    fs::remove(dir / "first.lbx");
    ASSERT_EQ(lib.list(true).size(), 1u);
    EXPECT_THROW(lib.skeleton("first"), cluster::NotFoundError);
    fs::remove_all(dir);
}

TEST(BrickLibrary, RefusesAMissingDataDirectory) {
    EXPECT_THROW(bricks::BrickLibrary("/nonexistent/lightbox-data", 1 << 20),
                 cluster::NotFoundError);
}
