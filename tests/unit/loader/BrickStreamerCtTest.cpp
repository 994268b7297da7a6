/// @brief The streamer and residency table on the bundled CT's light-field working set: every
/// brick against the reader, no hole under a small pool, and decode throughput (printed).
#include "BundledCt.h"
#include "Subprocess.h"
#include "TestData.h"

#include "lightbox/loader/BrickStreamer.h"
#include "lightbox/loader/ResidencyTable.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <set>

using namespace lightbox;
using namespace lightbox::loader;
using namespace std::chrono_literals;

namespace {

const std::filesystem::path kConfig = LIGHTBOX_CONFIG_DIR;

class StreamerCt : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = test::scratchDir("streamer-ct");
        test::ProcessResult r;
        const auto store = test::ingestBundledCt(dir_, {"--no-gradients"}, r);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        reader_ = std::make_unique<brick::BrickStoreReader>(store);
        display_ = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    }
    static void TearDownTestSuite() {
        reader_.reset();
        std::filesystem::remove_all(dir_);
    }

    /// MIP on the 96-projector display with the volume centred on the screen.
    static WorkingSet mipWorkingSet() {
        const auto& g = reader_->metadata().geometry;
        const brick::Vec3d c = g.voxelToPatient({0.5 * double(g.dims[0] - 1),
                                                 0.5 * double(g.dims[1] - 1),
                                                 0.5 * double(g.dims[2] - 1)});
        scene_.mode = display::RenderMode::Mip;
        scene_.model = display::Mat4{};
        scene_.model.m[3] = -c[0];
        scene_.model.m[7] = -c[1];
        scene_.model.m[11] = -c[2];
        SelectionRequest r;
        r.display = &display_;
        r.scene = &scene_;
        r.channels = channelsForMode(scene_.mode, reader_->metadata());
        return selectWorkingSet(*reader_, r);
    }

    static inline std::filesystem::path dir_;
    static inline std::unique_ptr<brick::BrickStoreReader> reader_;
    static inline display::DisplayModel display_;
    static inline display::Scene scene_;
};

}  // namespace

TEST_F(StreamerCt, StreamsTheLightFieldWorkingSetExactly) {
    const WorkingSet ws = mipWorkingSet();
    ASSERT_GT(ws.resident.size(), 100u);
    std::vector<std::uint32_t> nodes;
    for (const auto& n : ws.resident) nodes.push_back(n.node);
    const ChannelNeeds needs = channelsForMode(display::RenderMode::Mip, reader_->metadata());
    ASSERT_FALSE(needs.gradient);
    for (int threads : {1, 2}) {
        BrickStreamer s(*reader_, needs, BrickStreamerOptions{threads, 64});
        std::vector<DecodedBrick> out;
        out.reserve(nodes.size());
        const auto t0 = std::chrono::steady_clock::now();
        s.request(nodes);
        int idleWaits = 0;
        while (s.queued() > 0 && idleWaits < 60) {
            if (!s.wait(1000ms)) {
                ++idleWaits;
                continue;
            }
            for (auto& b : s.take(16)) out.push_back(std::move(b));
        }
        const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                               .count();
        ASSERT_EQ(out.size(), nodes.size());
        std::uint64_t bytes = 0;
        for (std::size_t i = 0; i < out.size(); ++i) {
            ASSERT_TRUE(out[i].error.empty()) << out[i].error;
            if (threads == 1) {
                EXPECT_EQ(out[i].node, nodes[i]);  // request order
            }
            const auto expected = reader_->decode(out[i].node, brick::Channel::Scalar);
            ASSERT_TRUE(out[i].channels[0] == expected) << "node " << out[i].node;
            EXPECT_TRUE(out[i].channels[1].empty());
            bytes += expected.size();
        }
        EXPECT_EQ(bytes, ws.residentBytes[0]);
        EXPECT_LE(s.stats().peakHeld, 64u);
        std::printf("[ streamer ] CT holovizio-96 MIP working set: %zu bricks, %.1f MiB decoded "
                    "in %.3f s with %d worker(s): %.0f bricks/s, %.0f MiB/s\n",
                    out.size(), bytes / 1048576.0, sec, threads, out.size() / sec,
                    bytes / 1048576.0 / sec);
    }
}

TEST_F(StreamerCt, ASmallPoolLeavesNoHoleAndConvergesWhenItFits) {
    const WorkingSet ws = mipWorkingSet();
    const ChannelNeeds needs = channelsForMode(display::RenderMode::Mip, reader_->metadata());
    // The coarse levels (pinned) are part of this working set: what the pool must hold.
    const auto pins = pinnedNodes(*reader_, 64);
    std::set<std::uint32_t> wanted(pins.begin(), pins.end());
    for (const auto& n : ws.resident) wanted.insert(n.node);
    const int needed = int(wanted.size());
    for (int slots : {64, needed}) {
        ResidencyTable table(slots);
        ASSERT_FALSE(pins.empty());
        for (auto n : pins) table.pin(n);
        const bool fits = slots >= needed;
        BrickStreamer s(*reader_, needs, BrickStreamerOptions{2, 32});
        for (int frame = 0; frame < 3; ++frame) {  // the same view: later frames load nothing
            const auto missing = table.beginFrame(ws);
            if (frame > 0 && fits) {
                EXPECT_TRUE(missing.empty()) << "frame " << frame;
            }
            s.request(missing);
            int idleWaits = 0;
            while (s.queued() > 0 && idleWaits < 60) {
                if (!s.wait(1000ms)) {
                    ++idleWaits;
                    continue;
                }
                for (auto& b : s.take(16)) table.assign(b.node);
            }
            ASSERT_EQ(s.queued(), 0u);
            for (auto n : pins) EXPECT_TRUE(table.slotOf(n)) << "pinned " << n;
            std::set<std::uint32_t> resident;
            for (const auto& leaf : ws.leaves) {
                if (leaf.state == LeafState::Culled) continue;
                const auto stand = table.residentAncestor(*reader_, leaf.node);
                ASSERT_TRUE(stand) << "leaf " << leaf.node << " is a hole";
                if (fits) {
                    EXPECT_EQ(*stand, leaf.node);
                }
            }
            EXPECT_LE(table.residentCount(), slots);
        }
    }
}
