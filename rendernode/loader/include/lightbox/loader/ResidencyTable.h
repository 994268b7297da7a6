/// @brief Which node each GPU brick-pool slot holds, what a frame still needs loaded and which
/// slot to reuse: least recently wanted first, never a pinned node (nor, but for a pin, one
/// wanted this frame).
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/loader/WorkingSetSelector.h"

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace lightbox::loader {

/// CPU bookkeeping for a fixed-capacity brick pool; the GL thread drives it once per frame:
///   missing = table.beginFrame(ws); streamer.request(missing);
///   for each brick taken: if (auto a = table.assign(brick.node)) upload into a->slot.
/// Pinned nodes count as wanted in every frame, so beginFrame lists them until they are
/// resident, assign keeps free slots for them and never evicts them. Not thread safe (one
/// render thread owns it).
class ResidencyTable {
public:
    /// Throws std::invalid_argument for slotCount < 1.
    explicit ResidencyTable(int slotCount);

    int slotCount() const { return static_cast<int>(slots_.size()); }
    std::optional<int> slotOf(std::uint32_t node) const;
    /// The node a slot holds, nothing for a free slot. Throws std::out_of_range.
    std::optional<std::uint32_t> nodeIn(int slot) const;

    /// Starts a frame: the pinned nodes and the working set's `resident` list are wanted now.
    /// Returns the wanted nodes that are not resident, each once: missing pinned nodes first
    /// (in pin order), then the working set's in its order (parents first, coarse first).
    std::vector<std::uint32_t> beginFrame(const WorkingSet& ws);
    /// Same, for a plain list of wanted nodes in priority order.
    std::vector<std::uint32_t> beginFrame(const std::vector<std::uint32_t>& wanted);

    struct Assignment {
        int slot = 0;
        std::optional<std::uint32_t> evicted;  ///< the node that slot held, now not resident
    };
    /// A slot for a freshly decoded node: its own slot if already resident (no eviction),
    /// else a free slot (lowest first), else the slot of the least recently wanted node that
    /// is neither wanted this frame nor pinned (never-wanted nodes first, then lowest slot
    /// among equals). Free slots are reserved for pinned nodes not yet resident: a node that
    /// is not pinned takes a free slot only while more remain than those pins need, else it
    /// evicts as above. A pinned node that finds no such victim evicts the lowest slot of an
    /// unpinned node wanted this frame (the coarse stand-in comes first). nullopt, changing
    /// nothing, when no rule gives a slot. O(slots + pins).
    std::optional<Assignment> assign(std::uint32_t node);
    /// Frees the node's slot (e.g. its upload failed); false when it was not resident.
    bool release(std::uint32_t node);

    /// Pinned nodes are never evicted: the root and the coarsest levels (pinnedNodes), so a
    /// coarse stand-in is always resident and the image is never holed.
    void pin(std::uint32_t node);
    void unpin(std::uint32_t node);
    bool isPinned(std::uint32_t node) const { return pinned_.count(node) != 0; }
    const std::vector<std::uint32_t>& pinnedList() const { return pinOrder_; }

    /// True when the node is in the latest beginFrame's wanted set (pinned nodes always are).
    bool wantedThisFrame(std::uint32_t node) const;

    /// The node itself if resident, else its nearest resident ancestor through the store's
    /// parent links, else nullopt. Throws std::out_of_range for a node the store lacks.
    std::optional<std::uint32_t> residentAncestor(const brick::BrickStoreReader& store,
                                                  std::uint32_t node) const;

    int residentCount() const { return static_cast<int>(slotOfNode_.size()); }
    std::uint64_t frame() const { return frame_; }
    /// Empties every slot and forgets when nodes were wanted (the pool was rebuilt, e.g. for
    /// new channels). Pins stay: they belong to the store, not to the pool.
    void clear();

private:
    void markWanted(std::uint32_t node, std::vector<std::uint32_t>& missing);

    std::vector<std::optional<std::uint32_t>> slots_;
    std::unordered_map<std::uint32_t, int> slotOfNode_;
    std::unordered_map<std::uint32_t, std::uint64_t> lastWanted_;  // node -> frame (1-based)
    std::unordered_set<std::uint32_t> pinned_;
    std::vector<std::uint32_t> pinOrder_;
    std::uint64_t frame_ = 0;
};

/// The nodes to pin for a pool of `maxSlots` pinned slots: whole levels from the root down
/// while their running total fits (the root alone when maxSlots is 1; none when 0), parents
/// first in node-table order.
std::vector<std::uint32_t> pinnedNodes(const brick::BrickStoreReader& store, int maxSlots);

}  // namespace lightbox::loader
