/// @brief Builds the working set's octree index with ropes, and walks it as the shader does.
#include "lightbox/loader/OctreeIndex.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <stdexcept>
#include <unordered_map>

namespace lightbox::loader {

using display::Vec3;
using namespace index_layout;

namespace {

double& axis(Vec3& v, int a) { return a == 0 ? v.x : (a == 1 ? v.y : v.z); }
double axis(const Vec3& v, int a) { return a == 0 ? v.x : (a == 1 ? v.y : v.z); }

}  // namespace

OctreeIndex OctreeIndex::build(const brick::BrickStoreReader& store, const WorkingSet& ws,
                               const std::function<int(const SelectionLeaf&)>& slotFor) {
    OctreeIndex ix;
    const auto& g = store.metadata().geometry;
    ix.dims_ = {int(g.dims[0]), int(g.dims[1]), int(g.dims[2])};
    ix.brickSize_ = store.layout().brickSize();
    std::unordered_map<std::uint32_t, const SelectionLeaf*> leaves;
    for (const auto& l : ws.leaves) leaves.emplace(l.node, &l);

    const auto& nodes = store.nodes();
    auto entryOf = [&](std::uint32_t node) {
        IndexEntry e;
        const auto& n = nodes[node];
        e.level = n.level;
        e.brick = {std::int32_t(n.brick[0]), std::int32_t(n.brick[1]), std::int32_t(n.brick[2])};
        e.node = std::int32_t(node);
        return e;
    };
    ix.entries_.push_back(entryOf(store.rootIndex()));
    std::deque<int> open{0};
    while (!open.empty()) {
        const int at = open.front();
        open.pop_front();
        const std::uint32_t node = std::uint32_t(ix.entries_[at].node);
        if (auto it = leaves.find(node); it != leaves.end()) {
            ix.entries_[at].flags = LB_INDEX_FLAG_LEAF;
            ix.entries_[at].slot = slotFor(*it->second);
            continue;
        }
        const auto& n = nodes[node];
        if (n.level == 0 || n.childMask == 0)
            throw std::logic_error("octree index: the working set leaves node " +
                                   std::to_string(node) + " uncovered");
        const int first = int(ix.entries_.size());
        ix.entries_[at].firstChild = first;
        for (int c = 0; c < 8; ++c) {
            const std::uint32_t bx = 2 * n.brick[0] + (c & 1), by = 2 * n.brick[1] + ((c >> 1) & 1),
                                bz = 2 * n.brick[2] + ((c >> 2) & 1);
            const auto child = store.findNode(n.level - 1, bx, by, bz);
            if (child) {
                ix.entries_.push_back(entryOf(*child));
                open.push_back(first + c);
            } else {
                IndexEntry e;
                e.level = n.level - 1;
                e.brick = {std::int32_t(bx), std::int32_t(by), std::int32_t(bz)};
                e.flags = LB_INDEX_FLAG_LEAF | LB_INDEX_FLAG_OUTSIDE;
                ix.entries_.push_back(e);
            }
        }
    }

    for (auto& e : ix.entries_) {
        for (int a = 0; a < 3; ++a)
            if (e.brick[std::size_t(a)] < 0 || e.brick[std::size_t(a)] >= LB_INDEX_BRICKS_PER_AXIS)
                throw std::invalid_argument(
                    "octree index: more than " + std::to_string(LB_INDEX_BRICKS_PER_AXIS) +
                    " bricks along an axis (use larger bricks)");
        e.packedBrick = e.brick[0] | e.brick[1] << 10 | e.brick[2] << 20;
    }

    // Ropes: descend by brick coordinates to the same level across each face, stopping early
    // at a leaf where the index is coarser.
    for (auto& e : ix.entries_) {
        const std::int64_t span = std::int64_t(ix.brickSize_) << e.level;
        for (int f = 0; f < 6; ++f) {
            const int a = f / 2;
            std::array<std::int64_t, 3> nb{e.brick[0], e.brick[1], e.brick[2]};
            nb[a] += (f & 1) ? 1 : -1;
            const std::int64_t grid = (ix.dims_[a] + span - 1) / span;
            if (nb[a] < 0 || nb[a] >= grid) {
                e.neighbours[f] = LB_INDEX_NO_ENTRY;
                continue;
            }
            int at = 0;
            while (ix.entries_[at].firstChild >= 0 && ix.entries_[at].level > e.level) {
                const int shift = ix.entries_[at].level - 1 - e.level;
                const int octant = int((nb[0] >> shift) & 1) | int(((nb[1] >> shift) & 1) << 1) |
                                   int(((nb[2] >> shift) & 1) << 2);
                at = ix.entries_[at].firstChild + octant;
            }
            e.neighbours[f] = at;
        }
    }
    return ix;
}

void OctreeIndex::box(int entry, Vec3& lo, Vec3& hi) const {
    const IndexEntry& e = entries_.at(std::size_t(entry));
    const std::int64_t span = std::int64_t(brickSize_) << e.level;
    for (int a = 0; a < 3; ++a) {
        axis(lo, a) = double(e.brick[a] * span) - 0.5;
        axis(hi, a) = double(std::min<std::int64_t>((e.brick[a] + 1) * span, dims_[a])) - 0.5;
    }
}

int OctreeIndex::descend(int start, Vec3 p) const {
    int at = start;
    while (entries_[at].firstChild >= 0) {
        const IndexEntry& e = entries_[at];
        const std::int64_t half = std::int64_t(brickSize_) << (e.level - 1);
        int octant = 0;
        for (int a = 0; a < 3; ++a) {
            const std::int64_t split = (2 * e.brick[a] + 1) * half;
            // The upper child exists only where the split lies inside the volume.
            if (split < dims_[a] && axis(p, a) >= double(split) - 0.5) octant |= 1 << a;
        }
        at = e.firstChild + octant;
    }
    return at;
}

void OctreeIndex::walk(Vec3 o, Vec3 d, double t0, double t1,
                       const std::function<void(int, double, double)>& visit) const {
    if (!(t0 <= t1)) return;
    const Vec3 volLo{-0.5, -0.5, -0.5};
    const Vec3 volHi{dims_[0] - 0.5, dims_[1] - 0.5, dims_[2] - 0.5};
    auto clampToVolume = [&](Vec3 p) {
        for (int a = 0; a < 3; ++a)
            axis(p, a) = std::clamp(axis(p, a), axis(volLo, a), axis(volHi, a));
        return p;
    };
    int at = descend(0, clampToVolume(o + d * t0));
    double tCur = t0;
    // Each step crosses one face forward along one axis, so the leaves a segment meets bound
    // the loop; the cap only guards against a broken index.
    const std::size_t cap = 4 * entries_.size() + 16;
    for (std::size_t step = 0; step < cap; ++step) {
        Vec3 lo, hi;
        box(at, lo, hi);
        double tExit = std::numeric_limits<double>::infinity();
        int exitAxis = -1;
        for (int a = 0; a < 3; ++a) {
            const double da = axis(d, a);
            if (da == 0) continue;
            const double t = ((da > 0 ? axis(hi, a) : axis(lo, a)) - axis(o, a)) / da;
            if (t < tExit) {
                tExit = t;
                exitAxis = a;
            }
        }
        const double tb = std::min(tExit, t1);
        visit(at, tCur, std::max(tCur, tb));
        if (exitAxis < 0 || tExit >= t1) return;
        const bool forward = axis(d, exitAxis) > 0;
        const int next = entries_[at].neighbours[2 * exitAxis + (forward ? 1 : 0)];
        if (next < 0) return;
        Vec3 p = clampToVolume(o + d * tExit);
        axis(p, exitAxis) = forward ? axis(hi, exitAxis) : axis(lo, exitAxis);
        at = descend(next, p);
        tCur = std::max(tCur, tExit);
    }
}

}  // namespace lightbox::loader
