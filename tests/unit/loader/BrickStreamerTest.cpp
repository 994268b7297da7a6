/// @brief The brick streamer against the store reader's own decode: channels per mode, priority
/// order, queue replacement, corrupt blobs, the bound on held bricks and teardown mid-stream.
#include "StreamTestStore.h"

#include "lightbox/loader/BrickStreamer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <thread>

using namespace lightbox;
using namespace lightbox::loader;
using brick::Channel;
using namespace std::chrono_literals;

namespace {

constexpr ChannelNeeds kScalarOnly{true, false, false};  // MIP, X-ray
constexpr ChannelNeeds kShaded{true, true, false};       // DVR, iso
constexpr ChannelNeeds kLabelsOnly{false, false, true};
constexpr ChannelNeeds kEverything{true, true, true};

class StreamerTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = test::scratchDir("streamer");
        path_ = test::buildStreamTestStore(dir_, "s.lbx");
        reader_ = std::make_unique<brick::BrickStoreReader>(path_);
    }
    static void TearDownTestSuite() {
        reader_.reset();
        std::filesystem::remove_all(dir_);
    }

    static std::vector<std::uint32_t> allNodes() {
        std::vector<std::uint32_t> v(reader_->nodes().size());
        for (std::uint32_t i = 0; i < v.size(); ++i) v[i] = i;
        return v;
    }
    static std::vector<std::uint32_t> shuffled(std::uint32_t seed) {
        auto v = allNodes();
        std::mt19937 rng(seed);
        std::shuffle(v.begin(), v.end(), rng);
        return v;
    }

    /// Takes everything until the streamer has nothing queued; fails after a generous bound
    /// on empty waits (a lost wake-up would otherwise hang until the ctest timeout).
    static std::vector<DecodedBrick> drain(BrickStreamer& s, std::size_t chunk) {
        std::vector<DecodedBrick> out;
        int idleWaits = 0;
        while (s.queued() > 0) {
            if (!s.wait(1000ms)) {
                EXPECT_LT(++idleWaits, 60) << "the streamer stopped making progress";
                if (idleWaits >= 60) break;
                continue;
            }
            for (auto& b : s.take(chunk)) out.push_back(std::move(b));
        }
        return out;
    }

    /// The brick equals the reader's decode for every requested stored channel, and the
    /// others are empty.
    static void expectMatchesReader(const brick::BrickStoreReader& r, const DecodedBrick& b,
                                    ChannelNeeds needs) {
        ASSERT_TRUE(b.error.empty()) << b.error;
        EXPECT_EQ(b.requested.scalar, needs.scalar);
        EXPECT_EQ(b.requested.gradient, needs.gradient);
        EXPECT_EQ(b.requested.label, needs.label);
        const auto& rec = r.nodes()[b.node];
        for (int c = 0; c < brick::kChannelCount; ++c) {
            const auto ch = Channel(c);
            const bool stored = rec.channels[std::size_t(c)].codec != brick::Codec::Absent;
            if (needs.needs(ch) && stored) {
                const auto expected = r.decode(b.node, ch);
                ASSERT_EQ(b.channels[std::size_t(c)].size(), expected.size())
                    << "node " << b.node << " channel " << c;
                EXPECT_TRUE(b.channels[std::size_t(c)] == expected)
                    << "node " << b.node << " channel " << c;
            } else {
                EXPECT_TRUE(b.channels[std::size_t(c)].empty())
                    << "node " << b.node << " channel " << c << " was not asked for";
            }
        }
    }

    /// Waits (without a time assertion) until `pred(stats)` holds; false after 30 s.
    template <typename Pred>
    static bool eventually(const BrickStreamer& s, Pred pred) {
        for (int i = 0; i < 30000; ++i) {
            if (pred(s.stats())) return true;
            std::this_thread::sleep_for(1ms);
        }
        return false;
    }

    static inline std::filesystem::path dir_, path_;
    static inline std::unique_ptr<brick::BrickStoreReader> reader_;
};

}  // namespace

TEST_F(StreamerTest, StoreHasEveryChannelAndCodecTheTestsRelyOn) {
    // Guards the fixture: without these the checks below would pass vacuously.
    std::set<brick::Codec> scalarCodecs;
    int withGradient = 0, withLabel = 0;
    for (const auto& n : reader_->nodes()) {
        scalarCodecs.insert(n.channels[0].codec);
        withGradient += n.channels[1].codec != brick::Codec::Absent;
        withLabel += n.channels[2].codec != brick::Codec::Absent;
    }
    EXPECT_EQ(reader_->nodes().size(), 95u);
    EXPECT_TRUE(scalarCodecs.count(brick::Codec::Constant));
    EXPECT_TRUE(scalarCodecs.count(brick::Codec::Zstd) || scalarCodecs.count(brick::Codec::Raw));
    EXPECT_EQ(withGradient, int(reader_->nodes().size()));
    EXPECT_EQ(withLabel, int(reader_->nodes().size()));
}

TEST_F(StreamerTest, EveryBrickEqualsTheReadersDecodeForTheRequestedChannelsOnly) {
    for (const ChannelNeeds needs : {kScalarOnly, kShaded, kLabelsOnly, kEverything}) {
        BrickStreamer s(*reader_, needs, BrickStreamerOptions{3, 8});
        const auto order = shuffled(7);
        s.request(order);
        EXPECT_EQ(s.queued(), order.size());
        const auto out = drain(s, 5);
        std::multiset<std::uint32_t> got;
        for (const auto& b : out) {
            got.insert(b.node);
            expectMatchesReader(*reader_, b, needs);
        }
        EXPECT_EQ(got, std::multiset<std::uint32_t>(order.begin(), order.end()));
        EXPECT_EQ(s.stats().decoded, order.size());  // nothing decoded twice
        EXPECT_LE(s.stats().peakHeld, 8u);
    }
}

TEST_F(StreamerTest, OneWorkerHandsBricksOutInRequestOrderAndIgnoresRepeats) {
    BrickStreamer s(*reader_, kScalarOnly, BrickStreamerOptions{1, 4});
    auto order = shuffled(11);
    auto withRepeats = order;
    withRepeats.insert(withRepeats.begin() + 10, order[3]);
    withRepeats.push_back(order[0]);
    s.request(withRepeats);
    EXPECT_EQ(s.queued(), order.size());
    std::vector<std::uint32_t> got;
    std::size_t chunk = 1;
    int idleWaits = 0;
    while (s.queued() > 0 && idleWaits < 60) {
        if (!s.wait(1000ms)) {
            ++idleWaits;
            continue;
        }
        for (const auto& b : s.take(chunk)) got.push_back(b.node);
        chunk = chunk % 5 + 1;  // vary how much each frame takes
    }
    EXPECT_EQ(got, order);
}

TEST_F(StreamerTest, ReplacingTheQueueDropsNotStartedNodesAndDecodesNothingTwice) {
    // One worker and room for 4: it decodes order[0..3], then waits for a take.
    BrickStreamer s(*reader_, kScalarOnly, BrickStreamerOptions{1, 4});
    const auto a = shuffled(3);
    s.request(a);
    ASSERT_TRUE(eventually(s, [](const BrickStreamerStats& st) {
        return st.ready == 4 && st.decoding == 0;
    }));
    EXPECT_EQ(s.stats().decoded, 4u);
    EXPECT_EQ(s.stats().pending, a.size() - 4);

    // The new queue keeps a[0] and a[2] (decoded), drops a[1] and a[3] (decoded) and every
    // other node of `a` not listed (never started), and lists a[0] and a[2] late.
    std::vector<std::uint32_t> b;
    for (std::size_t i = 40; i < 60; ++i) b.push_back(a[i]);
    std::reverse(b.begin(), b.end());
    b.insert(b.begin() + 5, a[2]);
    b.push_back(a[0]);
    s.request(b);
    EXPECT_EQ(s.queued(), b.size());
    EXPECT_EQ(s.stats().dropped, 2u);

    const auto out = drain(s, 1);
    std::vector<std::uint32_t> got;
    for (const auto& d : out) {
        got.push_back(d.node);
        expectMatchesReader(*reader_, d, kScalarOnly);
    }
    EXPECT_EQ(std::multiset<std::uint32_t>(got.begin(), got.end()),
              std::multiset<std::uint32_t>(b.begin(), b.end()));
    EXPECT_EQ(s.stats().decoded, 4u + b.size() - 2);  // a[0], a[2] not decoded again
    // The nodes decoded after the replacement come out in b's order (a[0] and a[2] were
    // ready early and may come out earlier than their rank).
    std::vector<std::uint32_t> fresh, expectedFresh;
    for (auto n : got)
        if (n != a[0] && n != a[2]) fresh.push_back(n);
    for (auto n : b)
        if (n != a[0] && n != a[2]) expectedFresh.push_back(n);
    EXPECT_EQ(fresh, expectedFresh);
}

TEST_F(StreamerTest, ABrickInFlightThatTheNewRequestDropsNeverComesOut) {
    const auto order = shuffled(17);
    const std::vector<std::uint32_t> a(order.begin(), order.begin() + 40);
    const std::vector<std::uint32_t> b(order.begin() + 40, order.end());
    int caught = 0;
    for (int round = 0; round < 60; ++round) {
        BrickStreamer s(*reader_, kEverything, BrickStreamerOptions{1, 64});
        s.request(a);
        // Replace the queue while the worker holds a node of `a` (when the poll catches it;
        // otherwise this round checks a plain replacement).
        for (int spin = 0; spin < 100000 && s.stats().decoding == 0; ++spin) {
        }
        caught += s.stats().decoding > 0;
        s.request(b);
        std::multiset<std::uint32_t> got;
        for (const auto& d : drain(s, 8)) got.insert(d.node);
        ASSERT_EQ(got, std::multiset<std::uint32_t>(b.begin(), b.end())) << "round " << round;
    }
    EXPECT_GT(caught, 0);  // some rounds really replaced the queue under a running decode
}

TEST_F(StreamerTest, DecodedBricksComeOutMostWantedFirst) {
    // Decode all 95 with room for all, then re-rank by a new request: take() sorts by it.
    BrickStreamer s(*reader_, kScalarOnly, BrickStreamerOptions{4, 200});
    s.request(allNodes());
    ASSERT_TRUE(s.waitIdle(30000ms));
    ASSERT_EQ(s.stats().ready, reader_->nodes().size());
    const auto order = shuffled(5);
    s.request(order);
    EXPECT_EQ(s.stats().decoded, order.size());
    std::vector<std::uint32_t> got;
    for (auto& d : s.take(30)) got.push_back(d.node);
    for (auto& d : s.take(1000)) got.push_back(d.node);
    EXPECT_EQ(got, order);
}

TEST_F(StreamerTest, FlippedByteInOneBlobGivesThatNodeAnErrorAndTheOthersAreFine) {
    std::ifstream in(path_, std::ios::binary);
    std::vector<char> raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    // The first node (in table order) whose scalar channel has stored bytes.
    std::uint32_t victim = 0;
    bool found = false;
    for (std::uint32_t i = 0; i < reader_->nodes().size() && !found; ++i) {
        const auto& c = reader_->nodes()[i].channels[0];
        if ((c.codec == brick::Codec::Zstd || c.codec == brick::Codec::Raw) && c.storedSize > 0) {
            victim = i;
            found = true;
            raw[c.offset + c.storedSize / 2] ^= 0x10;
        }
    }
    ASSERT_TRUE(found);
    const auto bytes = std::as_bytes(std::span(raw));
    brick::BrickStoreReader corrupt(bytes);  // blob checksums are checked on decode only
    ASSERT_THROW(corrupt.decode(victim, Channel::Scalar), brick::StoreError);

    for (int threads : {1, 3}) {
        BrickStreamer s(corrupt, kShaded, threads);
        s.request(shuffled(21));
        const auto out = drain(s, 7);
        ASSERT_EQ(out.size(), reader_->nodes().size());
        for (const auto& b : out) {
            if (b.node == victim) {
                EXPECT_NE(b.error.find("node " + std::to_string(victim)), std::string::npos)
                    << b.error;
                EXPECT_NE(b.error.find("scalar"), std::string::npos) << b.error;
                EXPECT_EQ(b.error.find('\n'), std::string::npos);
                for (const auto& c : b.channels) EXPECT_TRUE(c.empty());
            } else {
                expectMatchesReader(*reader_, b, kShaded);  // the intact file's decode
            }
        }
    }
}

TEST_F(StreamerTest, HeldBricksNeverExceedTheBoundAndWorkersWaitForATake) {
    const std::size_t n = reader_->nodes().size();
    BrickStreamer s(*reader_, kEverything, BrickStreamerOptions{4, 5});
    s.request(allNodes());
    // Stalled on the bound: nothing in flight, five decoded, the rest untouched.
    ASSERT_TRUE(s.waitIdle(30000ms));
    auto st = s.stats();
    EXPECT_EQ(st.ready, 5u);
    EXPECT_EQ(st.decoding, 0u);
    EXPECT_EQ(st.decoded, 5u);
    EXPECT_EQ(st.pending, n - 5);
    ASSERT_EQ(s.take(2).size(), 2u);
    ASSERT_TRUE(s.waitIdle(30000ms));
    st = s.stats();
    EXPECT_EQ(st.ready, 5u);
    EXPECT_EQ(st.decoded, 7u);
    const auto rest = drain(s, 1);
    EXPECT_EQ(rest.size(), n - 2);
    EXPECT_EQ(s.stats().peakHeld, 5u);
}

TEST_F(StreamerTest, ChannelChangeDropsOlderDecodesAndUsesTheNewChannels) {
    BrickStreamer s(*reader_, kScalarOnly, BrickStreamerOptions{2, 6});
    s.request(shuffled(1));
    ASSERT_TRUE(s.wait(30000ms));
    ASSERT_FALSE(s.take(3).empty());
    s.setChannels(kShaded);
    EXPECT_EQ(s.queued(), 0u);
    EXPECT_TRUE(s.take(100).empty());
    const auto order = shuffled(2);
    s.request(order);
    const auto out = drain(s, 4);
    std::multiset<std::uint32_t> got;
    for (const auto& b : out) {
        got.insert(b.node);
        expectMatchesReader(*reader_, b, kShaded);  // gradients present: new channels
    }
    EXPECT_EQ(got, std::multiset<std::uint32_t>(order.begin(), order.end()));
}

TEST_F(StreamerTest, UnknownNodeIsRefusedWithoutTouchingTheQueue) {
    BrickStreamer s(*reader_, kScalarOnly, BrickStreamerOptions{1, 2});
    s.request({0, 1, 2});
    const auto n = std::uint32_t(reader_->nodes().size());
    EXPECT_THROW(s.request({3, n}), std::out_of_range);
    const auto out = drain(s, 10);
    ASSERT_EQ(out.size(), 3u);
    EXPECT_EQ(out[0].node, 0u);
    EXPECT_EQ(out[1].node, 1u);
    EXPECT_EQ(out[2].node, 2u);
    EXPECT_THROW(BrickStreamer(*reader_, kScalarOnly, 0), std::invalid_argument);
    EXPECT_THROW(BrickStreamer(*reader_, kScalarOnly, BrickStreamerOptions{2, 0}),
                 std::invalid_argument);
}

TEST_F(StreamerTest, EmptyRequestWakesAWaiter) {
    BrickStreamer s(*reader_, kScalarOnly, 2);
    EXPECT_FALSE(s.wait(10ms));  // nothing queued: returns at once, nothing to take
    s.request({});
    EXPECT_EQ(s.queued(), 0u);
    EXPECT_TRUE(s.waitIdle(1000ms));
}

TEST_F(StreamerTest, DestructionMidStreamNeitherHangsNorLeaks) {
    std::mt19937 rng(99);
    for (int round = 0; round < 60; ++round) {
        const int threads = 1 + round % 4;
        const std::size_t maxHeld = 1 + std::size_t(rng() % 10);
        auto s = std::make_unique<BrickStreamer>(*reader_, kEverything,
                                                 BrickStreamerOptions{threads, maxHeld});
        if (round % 5 != 0) s->request(shuffled(std::uint32_t(round)));
        switch (round % 3) {
            case 0: break;  // destroyed with decodes in flight or just started
            case 1: s->wait(50ms); s->take(std::size_t(rng() % 3)); break;
            case 2: s->waitIdle(5000ms); break;  // workers parked on the bound
        }
        s.reset();
    }
    SUCCEED();  // the checks are the ctest TIMEOUT and, under ASan, the leak report
}

TEST_F(StreamerTest, ConcurrentRequestsAndTakesStayConsistent) {
    BrickStreamer s(*reader_, kShaded, BrickStreamerOptions{3, 7});
    std::atomic<bool> done{false};
    std::thread requester([&] {
        std::mt19937 rng(5);
        for (int i = 0; i < 300; ++i) {
            auto v = shuffled(rng());
            v.resize(1 + rng() % v.size());
            s.request(v);
            if (i % 7 == 0) s.setChannels(kShaded);  // same channels, new epoch
            std::this_thread::sleep_for(std::chrono::microseconds(rng() % 500));
        }
        done = true;
    });
    std::size_t taken = 0;
    while (!done) {
        if (!s.wait(2ms)) std::this_thread::sleep_for(100us);  // nothing queued just now
        for (const auto& b : s.take(3)) {
            expectMatchesReader(*reader_, b, kShaded);
            ++taken;
        }
    }
    requester.join();
    // After the last request, a final one is served exactly: each node once.
    s.request(allNodes());
    const auto out = drain(s, 9);
    std::multiset<std::uint32_t> got;
    for (const auto& b : out) got.insert(b.node);
    const auto all = allNodes();
    EXPECT_EQ(got, std::multiset<std::uint32_t>(all.begin(), all.end()));
    EXPECT_GT(taken, 0u);  // the takes did overlap the requests
}
