/// @brief The residency table against a brute-force model over random working-set sequences,
/// the pinned set per level count, and the table and streamer driven together frame by frame.
#include "StreamTestStore.h"

#include "lightbox/loader/BrickStreamer.h"
#include "lightbox/loader/ResidencyTable.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <set>

using namespace lightbox;
using namespace lightbox::loader;
using namespace std::chrono_literals;

namespace {

class ResidencyTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = test::scratchDir("residency");
        reader_ = std::make_unique<brick::BrickStoreReader>(
            test::buildStreamTestStore(dir_, "r.lbx"));
    }
    static void TearDownTestSuite() {
        reader_.reset();
        std::filesystem::remove_all(dir_);
    }

    static std::uint32_t nodeCount() { return std::uint32_t(reader_->nodes().size()); }

    /// The ancestor `up` levels above a node, from brick coordinates (not the parent links).
    static std::optional<std::uint32_t> ancestorByCoordinates(std::uint32_t node, int up) {
        const auto& n = reader_->nodes()[node];
        if (n.level + up > reader_->layout().topLevel()) return std::nullopt;
        return reader_->findNode(n.level + up, n.brick[0] >> up, n.brick[1] >> up,
                                 n.brick[2] >> up);
    }

    /// A random working set: random nodes closed under ancestors, parents before children.
    static WorkingSet randomWorkingSet(std::mt19937& rng, std::size_t picks) {
        std::set<std::uint32_t> chosen;
        for (std::size_t i = 0; i < picks; ++i) {
            const auto n = std::uint32_t(rng() % nodeCount());
            for (int up = 0;; ++up) {
                const auto a = ancestorByCoordinates(n, up);
                if (!a) break;
                chosen.insert(*a);
            }
        }
        std::vector<std::uint32_t> v(chosen.begin(), chosen.end());
        std::shuffle(v.begin(), v.end(), rng);
        std::stable_sort(v.begin(), v.end(), [](std::uint32_t a, std::uint32_t b) {
            return reader_->nodes()[a].level > reader_->nodes()[b].level;
        });
        WorkingSet ws;
        for (auto n : v) ws.resident.push_back({n, reader_->nodes()[n].level, false});
        return ws;
    }

    static inline std::filesystem::path dir_;
    static inline std::unique_ptr<brick::BrickStoreReader> reader_;
};

/// Brute-force model: slot contents, and the wanted set of every frame since the last clear.
struct Model {
    std::vector<std::optional<std::uint32_t>> slots;
    std::vector<std::set<std::uint32_t>> history;
    std::vector<std::uint32_t> pinOrder;

    bool pinned(std::uint32_t n) const {
        return std::find(pinOrder.begin(), pinOrder.end(), n) != pinOrder.end();
    }
    std::optional<int> slotOf(std::uint32_t n) const {
        for (std::size_t s = 0; s < slots.size(); ++s)
            if (slots[s] == n) return int(s);
        return std::nullopt;
    }
    /// 1-based frame (since the last clear) that last wanted the node; 0 if none did.
    std::size_t lastWanted(std::uint32_t n) const {
        for (std::size_t f = history.size(); f > 0; --f)
            if (history[f - 1].count(n)) return f;
        return 0;
    }
    bool wantedNow(std::uint32_t n) const {
        return pinned(n) || (!history.empty() && history.back().count(n));
    }
};

}  // namespace

TEST_F(ResidencyTest, MatchesABruteForceModelOverRandomWorkingSetSequences) {
    const auto pins = pinnedNodes(*reader_, 15);
    for (int slotCount : {3, 12, 40}) {
        std::mt19937 rng(std::uint32_t(1000 + slotCount));
        ResidencyTable table(slotCount);
        Model m;
        m.slots.resize(std::size_t(slotCount));
        int evictions = 0, refusals = 0, pinOverWanted = 0;
        for (int frame = 0; frame < 300; ++frame) {
            // Pins change now and then: the root always, plus some coarse nodes.
            if (frame % 25 == 0) {
                for (auto n : m.pinOrder) table.unpin(n);
                m.pinOrder.clear();
                for (auto n : pins)
                    if (n == 0 || rng() % 3 == 0) {
                        if (int(m.pinOrder.size()) + 1 < slotCount) {
                            table.pin(n);
                            m.pinOrder.push_back(n);
                        }
                    }
            }
            if (frame % 60 == 59) {
                table.clear();
                for (auto& s : m.slots) s.reset();
                m.history.clear();
                EXPECT_EQ(table.residentCount(), 0);
            }

            const WorkingSet ws = randomWorkingSet(rng, 1 + rng() % 6);
            std::vector<std::uint32_t> expectedMissing;
            auto note = [&](std::uint32_t n) {
                if (!m.slotOf(n) && std::find(expectedMissing.begin(), expectedMissing.end(),
                                              n) == expectedMissing.end())
                    expectedMissing.push_back(n);
            };
            std::set<std::uint32_t> wanted(m.pinOrder.begin(), m.pinOrder.end());
            for (auto n : m.pinOrder) note(n);
            for (const auto& s : ws.resident) {
                note(s.node);
                wanted.insert(s.node);
            }
            m.history.push_back(wanted);
            const auto missing = table.beginFrame(ws);
            ASSERT_EQ(missing, expectedMissing) << "frame " << frame;

            // Pinning a resident node mid-frame protects it at once, though this frame's
            // beginFrame did not list it.
            if (frame % 7 == 3 && int(m.pinOrder.size()) + 1 < slotCount) {
                const auto s = std::size_t(rng() % m.slots.size());
                if (m.slots[s] && !m.pinned(*m.slots[s])) {
                    table.pin(*m.slots[s]);
                    m.pinOrder.push_back(*m.slots[s]);
                }
            }

            // Deliveries: most missing nodes in order, some skipped, some stale extras.
            std::vector<std::uint32_t> arrivals;
            for (auto n : missing)
                if (rng() % 5 != 0) arrivals.push_back(n);
            for (int i = 0; i < 2; ++i)
                arrivals.insert(arrivals.begin() + std::ptrdiff_t(rng() % (arrivals.size() + 1)),
                                std::uint32_t(rng() % nodeCount()));

            for (auto n : arrivals) {
                // Model expectation: own slot; else the lowest free slot unless the pins
                // not yet resident need every free one (a pin may always take it); else the
                // least recently wanted evictable node (lowest slot among equals); else, for
                // a pin only, the lowest slot of an unpinned node wanted now; else refusal.
                std::optional<int> expSlot = m.slotOf(n);
                std::optional<std::uint32_t> expEvicted;
                bool evictsWanted = false;
                if (!expSlot) {
                    int freeSlots = 0, pinsMissing = 0;
                    for (const auto& h : m.slots) freeSlots += !h.has_value();
                    for (auto p : m.pinOrder) pinsMissing += !m.slotOf(p).has_value();
                    if (freeSlots > 0 && (m.pinned(n) || freeSlots > pinsMissing)) {
                        for (std::size_t s = 0; s < m.slots.size() && !expSlot; ++s)
                            if (!m.slots[s]) expSlot = int(s);
                    }
                }
                if (!expSlot) {
                    std::size_t best = ~std::size_t(0);
                    for (std::size_t s = 0; s < m.slots.size(); ++s) {
                        if (!m.slots[s] || m.wantedNow(*m.slots[s])) continue;
                        if (m.lastWanted(*m.slots[s]) < best) {
                            best = m.lastWanted(*m.slots[s]);
                            expSlot = int(s);
                        }
                    }
                    for (std::size_t s = 0; s < m.slots.size() && !expSlot && m.pinned(n); ++s)
                        if (m.slots[s] && !m.pinned(*m.slots[s])) {
                            expSlot = int(s);
                            evictsWanted = true;
                        }
                    if (expSlot) expEvicted = m.slots[std::size_t(*expSlot)];
                }
                const auto a = table.assign(n);
                if (!expSlot) {
                    ASSERT_FALSE(a.has_value()) << "frame " << frame << " node " << n;
                    ++refusals;
                    continue;
                }
                ASSERT_TRUE(a.has_value()) << "frame " << frame << " node " << n;
                ASSERT_EQ(a->slot, *expSlot) << "frame " << frame << " node " << n;
                ASSERT_EQ(a->evicted, expEvicted) << "frame " << frame << " node " << n;
                if (a->evicted) {
                    ++evictions;
                    EXPECT_FALSE(m.pinned(*a->evicted));
                    EXPECT_EQ(m.wantedNow(*a->evicted), evictsWanted);
                    pinOverWanted += evictsWanted;
                }
                m.slots[std::size_t(a->slot)] = n;
            }
            if (rng() % 10 == 0) {  // a failed upload frees its slot
                const auto n = std::uint32_t(rng() % nodeCount());
                const bool was = m.slotOf(n).has_value();
                EXPECT_EQ(table.release(n), was);
                if (was) m.slots[std::size_t(*m.slotOf(n))].reset();
            }

            int resident = 0;
            for (int s = 0; s < slotCount; ++s) {
                ASSERT_EQ(table.nodeIn(s), m.slots[std::size_t(s)]);
                if (m.slots[std::size_t(s)]) {
                    ++resident;
                    EXPECT_EQ(table.slotOf(*m.slots[std::size_t(s)]), s);
                }
            }
            ASSERT_EQ(table.residentCount(), resident);
            ASSERT_LE(table.residentCount(), slotCount);
            for (int i = 0; i < 20; ++i) {
                const auto n = std::uint32_t(rng() % nodeCount());
                std::optional<std::uint32_t> expected;
                for (int up = 0; !expected; ++up) {
                    const auto anc = ancestorByCoordinates(n, up);
                    if (!anc) break;
                    if (m.slotOf(*anc)) expected = *anc;
                }
                ASSERT_EQ(table.residentAncestor(*reader_, n), expected) << "node " << n;
            }
        }
        // The sequences must have exercised eviction (and, with 3 slots, refusal).
        EXPECT_GT(evictions, 20) << slotCount << " slots";
        if (slotCount == 3) {
            EXPECT_GT(refusals, 0);
        }
        std::printf("[ residency ] %d slots: %d evictions, %d refusals, %d pins over wanted\n",
                    slotCount, evictions, refusals, pinOverWanted);
    }
}

TEST_F(ResidencyTest, PinnedNodesAreWholeLevelsFromTheRootWhileTheyFit) {
    const int top = reader_->layout().topLevel();
    std::map<int, int> perLevel;
    for (const auto& n : reader_->nodes()) ++perLevel[n.level];
    for (int maxSlots = 0; maxSlots <= int(nodeCount()) + 1; ++maxSlots) {
        int finest = top + 1, total = 0;
        for (int l = top; l >= 0; --l) {
            total += perLevel[l];
            if (total > maxSlots) break;
            finest = l;
        }
        std::vector<std::uint32_t> expected;
        for (int l = top; l >= finest; --l)
            for (std::uint32_t i = 0; i < nodeCount(); ++i)
                if (reader_->nodes()[i].level == l) expected.push_back(i);
        EXPECT_EQ(pinnedNodes(*reader_, maxSlots), expected) << maxSlots << " slots";
    }
    EXPECT_EQ(pinnedNodes(*reader_, 1), std::vector<std::uint32_t>{0});  // the root
    EXPECT_EQ(pinnedNodes(*reader_, int(nodeCount())).size(), nodeCount());
}

TEST_F(ResidencyTest, ClearKeepsPinsAndAPinnedNodeIsListedFirst) {
    ResidencyTable table(4);
    table.pin(0);
    WorkingSet ws;
    ws.resident.push_back({0, reader_->nodes()[0].level, false});
    ws.resident.push_back({1, reader_->nodes()[1].level, true});
    EXPECT_EQ(table.beginFrame(ws), (std::vector<std::uint32_t>{0, 1}));
    ASSERT_TRUE(table.assign(1));
    ASSERT_TRUE(table.assign(0));
    EXPECT_TRUE(table.beginFrame(ws).empty());
    table.clear();
    EXPECT_EQ(table.residentCount(), 0);
    EXPECT_TRUE(table.isPinned(0));
    EXPECT_EQ(table.beginFrame(std::vector<std::uint32_t>{}), std::vector<std::uint32_t>{0});
    EXPECT_THROW(ResidencyTable(0), std::invalid_argument);
    EXPECT_THROW(table.nodeIn(4), std::out_of_range);
    EXPECT_THROW(table.residentAncestor(*reader_, nodeCount()), std::out_of_range);
}

TEST_F(ResidencyTest, StreamerAndTableTogetherNeverLeaveAHole) {
    // The GL loop without GL: pinned coarse levels, a pool smaller than most working sets.
    const int slots = 24;
    ResidencyTable table(slots);
    const auto pins = pinnedNodes(*reader_, slots / 2);
    ASSERT_FALSE(pins.empty());
    for (auto n : pins) table.pin(n);
    BrickStreamer streamer(*reader_, ChannelNeeds{true, true, false},
                           BrickStreamerOptions{2, 6});
    std::mt19937 rng(77);
    std::map<int, std::uint32_t> uploaded;  // slot -> node whose brick went there
    for (int frame = 0; frame < 40; ++frame) {
        const WorkingSet ws = randomWorkingSet(rng, 1 + rng() % 8);
        streamer.request(table.beginFrame(ws));
        int idleWaits = 0;
        while (streamer.queued() > 0 && idleWaits < 60) {
            if (!streamer.wait(1000ms)) {
                ++idleWaits;
                continue;
            }
            for (auto& b : streamer.take(4)) {
                ASSERT_TRUE(b.error.empty()) << b.error;
                ASSERT_FALSE(b.channels[0].empty());
                if (const auto a = table.assign(b.node)) {
                    if (a->evicted) {
                        EXPECT_EQ(uploaded.at(a->slot), *a->evicted);
                    }
                    uploaded[a->slot] = b.node;
                }
            }
        }
        ASSERT_EQ(streamer.queued(), 0u);
        for (auto n : pins) EXPECT_TRUE(table.slotOf(n)) << "pinned node " << n;
        std::set<std::uint32_t> wanted(pins.begin(), pins.end());
        for (const auto& s : ws.resident) wanted.insert(s.node);
        for (const auto& s : ws.resident) {
            const auto stand = table.residentAncestor(*reader_, s.node);
            ASSERT_TRUE(stand) << "frame " << frame << ": node " << s.node << " is a hole";
            if (int(wanted.size()) <= slots) {
                EXPECT_EQ(*stand, s.node);
            }
        }
        for (const auto& [slot, node] : uploaded) EXPECT_EQ(table.nodeIn(slot), node);
    }
}
