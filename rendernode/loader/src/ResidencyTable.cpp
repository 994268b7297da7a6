/// @brief Residency table: slot contents, per-frame wanted marks and least-recently-wanted reuse.
#include "lightbox/loader/ResidencyTable.h"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace lightbox::loader {

ResidencyTable::ResidencyTable(int slotCount) {
    if (slotCount < 1) throw std::invalid_argument("ResidencyTable needs at least one slot");
    slots_.resize(static_cast<std::size_t>(slotCount));
}

std::optional<int> ResidencyTable::slotOf(std::uint32_t node) const {
    const auto it = slotOfNode_.find(node);
    if (it == slotOfNode_.end()) return std::nullopt;
    return it->second;
}

std::optional<std::uint32_t> ResidencyTable::nodeIn(int slot) const {
    if (slot < 0 || slot >= slotCount())
        throw std::out_of_range("slot " + std::to_string(slot) + " is not in the pool");
    return slots_[static_cast<std::size_t>(slot)];
}

void ResidencyTable::markWanted(std::uint32_t node, std::vector<std::uint32_t>& missing) {
    auto& last = lastWanted_[node];
    if (last == frame_) return;  // listed twice this frame
    last = frame_;
    if (!slotOfNode_.count(node)) missing.push_back(node);
}

std::vector<std::uint32_t> ResidencyTable::beginFrame(const std::vector<std::uint32_t>& wanted) {
    ++frame_;
    std::vector<std::uint32_t> missing;
    for (std::uint32_t n : pinOrder_) markWanted(n, missing);
    for (std::uint32_t n : wanted) markWanted(n, missing);
    return missing;
}

std::vector<std::uint32_t> ResidencyTable::beginFrame(const WorkingSet& ws) {
    std::vector<std::uint32_t> wanted;
    wanted.reserve(ws.resident.size());
    for (const auto& n : ws.resident) wanted.push_back(n.node);
    return beginFrame(wanted);
}

bool ResidencyTable::wantedThisFrame(std::uint32_t node) const {
    if (pinned_.count(node)) return true;
    const auto it = lastWanted_.find(node);
    return frame_ > 0 && it != lastWanted_.end() && it->second == frame_;
}

std::optional<ResidencyTable::Assignment> ResidencyTable::assign(std::uint32_t node) {
    if (const auto s = slotOf(node)) return Assignment{*s, std::nullopt};
    const bool pinnedNode = pinned_.count(node) != 0;

    // Free slots that pinned nodes still need are theirs: a finer node decoded first must not
    // take the slot the root's stand-in was waiting for.
    int freeSlots = 0, firstFree = -1;
    for (int s = 0; s < slotCount(); ++s)
        if (!slots_[static_cast<std::size_t>(s)]) {
            ++freeSlots;
            if (firstFree < 0) firstFree = s;
        }
    int reserved = 0;
    for (std::uint32_t p : pinOrder_) reserved += !slotOfNode_.count(p);

    int slot = -1;
    if (freeSlots > 0 && (pinnedNode || freeSlots > reserved)) slot = firstFree;

    std::optional<std::uint32_t> evicted;
    if (slot < 0) {
        std::uint64_t oldest = std::numeric_limits<std::uint64_t>::max();
        int wantedVictim = -1;
        for (int s = 0; s < slotCount(); ++s) {
            const auto& held = slots_[static_cast<std::size_t>(s)];
            if (!held || pinned_.count(*held)) continue;
            const auto it = lastWanted_.find(*held);
            const std::uint64_t last = it == lastWanted_.end() ? 0 : it->second;
            if (frame_ > 0 && last == frame_) {  // wanted this frame
                if (wantedVictim < 0) wantedVictim = s;
                continue;
            }
            if (last < oldest) {
                oldest = last;
                slot = s;
            }
        }
        // Last resort, for a pin only: a pinned stand-in outranks a node wanted this frame
        // (which beginFrame lists again next frame).
        if (slot < 0 && pinnedNode) slot = wantedVictim;
        if (slot < 0) return std::nullopt;
        evicted = slots_[static_cast<std::size_t>(slot)];
        slotOfNode_.erase(*evicted);
    }
    slots_[static_cast<std::size_t>(slot)] = node;
    slotOfNode_[node] = slot;
    return Assignment{slot, evicted};
}

bool ResidencyTable::release(std::uint32_t node) {
    const auto it = slotOfNode_.find(node);
    if (it == slotOfNode_.end()) return false;
    slots_[static_cast<std::size_t>(it->second)].reset();
    slotOfNode_.erase(it);
    return true;
}

void ResidencyTable::pin(std::uint32_t node) {
    if (pinned_.insert(node).second) pinOrder_.push_back(node);
}

void ResidencyTable::unpin(std::uint32_t node) {
    if (pinned_.erase(node)) pinOrder_.erase(std::find(pinOrder_.begin(), pinOrder_.end(), node));
}

std::optional<std::uint32_t> ResidencyTable::residentAncestor(
    const brick::BrickStoreReader& store, std::uint32_t node) const {
    const auto nodes = store.nodes();
    if (node >= nodes.size())
        throw std::out_of_range("node " + std::to_string(node) + " is not in the store");
    // The reader validated the links: every parent chain reaches the root (its own parent).
    for (;;) {
        if (slotOfNode_.count(node)) return node;
        const std::uint32_t parent = nodes[node].parent;
        if (parent == node) return std::nullopt;
        node = parent;
    }
}

void ResidencyTable::clear() {
    std::fill(slots_.begin(), slots_.end(), std::nullopt);
    slotOfNode_.clear();
    lastWanted_.clear();
}

std::vector<std::uint32_t> pinnedNodes(const brick::BrickStoreReader& store, int maxSlots) {
    const auto nodes = store.nodes();
    const int top = store.layout().topLevel();
    std::vector<std::size_t> perLevel(static_cast<std::size_t>(top) + 1, 0);
    for (const auto& n : nodes) ++perLevel[n.level];
    int lowest = top + 1;  // finest level pinned
    std::size_t total = 0;
    for (int l = top; l >= 0; --l) {
        total += perLevel[static_cast<std::size_t>(l)];
        if (total > static_cast<std::size_t>(std::max(maxSlots, 0))) break;
        lowest = l;
    }
    std::vector<std::uint32_t> out;
    for (int l = top; l >= lowest; --l)
        for (std::uint32_t i = 0; i < nodes.size(); ++i)
            if (nodes[i].level == l) out.push_back(i);
    return out;
}

}  // namespace lightbox::loader
