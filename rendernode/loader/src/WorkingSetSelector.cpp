/// @brief Working-set selection: the ideal LOD cut of the octree, then a budget fill by priority.
#include "lightbox/loader/WorkingSetSelector.h"

#include "lightbox/raycast/LevelOfDetail.h"

#include <algorithm>
#include <cmath>
#include <queue>
#include <stdexcept>

namespace lightbox::loader {

using brick::Channel;
using display::RenderMode;
using display::Vec3;

bool ChannelNeeds::needs(Channel c) const {
    switch (c) {
    case Channel::Scalar: return scalar;
    case Channel::Gradient: return gradient;
    case Channel::Label: return label;
    case Channel::Surface: return surface;
    }
    return false;
}

ChannelNeeds channelsForMode(RenderMode mode, const brick::StoreMetadata& store) {
    ChannelNeeds n;
    switch (mode) {
    case RenderMode::Dvr:
    case RenderMode::Iso:
    case RenderMode::Endoscopy: n.gradient = store.hasGradient; break;
    case RenderMode::Mip:
    case RenderMode::Xray: break;
    case RenderMode::Labels:
        n.scalar = false;
        n.label = store.hasLabels;
        break;
    }
    return n;
}

std::uint64_t decodedBytesPerNode(const brick::StoreMetadata& m, const ChannelNeeds& needs) {
    const std::uint64_t edge = std::uint64_t(m.brickSize) + 2 * brick::kApron;
    std::uint64_t perSample = 0;
    for (int c = 0; c < brick::kChannelCount; ++c)
        if (needs.needs(Channel(c))) perSample += brick::channelElementSize(m, Channel(c));
    return edge * edge * edge * perSample;
}

bool shadingUsesGradients(const display::Shading& s) { return s.diffuse != 0 || s.specular != 0; }

ChannelNeeds channelsForScene(const display::Scene& scene, const brick::StoreMetadata& store) {
    ChannelNeeds n = channelsForMode(scene.mode, store);
    const bool modulated = scene.mode == RenderMode::Dvr &&
                           (scene.boundaryEnhancement.enabled ||
                            scene.viewDependentTransparency.enabled);
    if (!shadingUsesGradients(scene.shading) && !modulated) n.gradient = false;
    return n;
}

std::uint64_t WorkingSet::totalResident() const {
    std::uint64_t s = 0;
    for (auto b : residentBytes) s += b;
    return s;
}

std::uint64_t WorkingSet::totalFullResolution() const {
    std::uint64_t s = 0;
    for (auto b : fullResolutionBytes) s += b;
    return s;
}

NodeBox nodeBox(const brick::BrickStoreReader& store, const display::Mat4& model,
                std::uint32_t node) {
    const brick::NodeRecord& n = store.nodes()[node];
    const brick::VolumeGeometry& g = store.metadata().geometry;
    const std::int64_t span = std::int64_t(store.layout().brickSize()) << n.level;
    // The region the node answers for, in level-0 cell coordinates, clipped to the volume, so
    // that a node's box is exactly the union of its children's.
    std::array<double, 3> lo{}, hi{};
    for (int a = 0; a < 3; ++a) {
        lo[a] = double(n.brick[a] * span) - 0.5;
        hi[a] = double(std::min<std::int64_t>((n.brick[a] + 1) * span, g.dims[a])) - 0.5;
    }
    NodeBox b;
    for (int c = 0; c < 8; ++c) {
        const brick::Vec3d p = g.voxelToPatient(
            {c & 1 ? hi[0] : lo[0], c & 2 ? hi[1] : lo[1], c & 4 ? hi[2] : lo[2]});
        b.corners[std::size_t(c)] = model.transformPoint({p[0], p[1], p[2]});
    }
    for (int a = 0; a < 3; ++a) {
        const Vec3 axis{g.direction[std::size_t(a)], g.direction[std::size_t(3 + a)],
                        g.direction[std::size_t(6 + a)]};
        const double edge = display::length(model.transformVector(axis * g.spacing[a]));
        b.voxelMm = std::max(b.voxelMm, edge * double(1 << n.level));
    }
    return b;
}

double finestResolutionMm(const display::DisplayModel& d, const display::Camera* camera,
                          const std::array<Vec3, 8>& corners) {
    // Every rule grows monotonically with depth (pinhole: along the view axis, light field:
    // |z|, panels: -z), which is linear over the box, so a corner is nearest, except that
    // |z| can reach 0 inside a box straddling the screen.
    double best = std::numeric_limits<double>::infinity();
    double zLo = best, zHi = -best;
    for (const Vec3& p : corners) {
        best = std::min(best, raycast::displayResolutionMm(d, camera, p));
        zLo = std::min(zLo, p.z);
        zHi = std::max(zHi, p.z);
    }
    if (d.kind == display::DisplayKind::Endoscope && camera) {
        // The endoscope's rule grows with the distance from the tip, which is not linear: the
        // box's nearest point may lie on a face or, with the tip inside, be the tip itself. The
        // world box of the corners holds the box, so its nearest point is no farther.
        Vec3 lo = corners[0], hi = corners[0];
        for (const Vec3& p : corners) {
            lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
            hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
        }
        const Vec3 e = camera->eye;
        const Vec3 nearest{std::clamp(e.x, lo.x, hi.x), std::clamp(e.y, lo.y, hi.y),
                           std::clamp(e.z, lo.z, hi.z)};
        best = std::min(best, raycast::displayResolutionMm(d, camera, nearest));
    }
    if (d.kind == display::DisplayKind::LightField && zLo < 0 && zHi > 0)
        best = std::min(best, raycast::displayResolutionMm(d, camera, {corners[0].x,
                                                                       corners[0].y, 0}));
    return best;
}

namespace {

struct Candidate {
    std::uint32_t node = 0;
    int level = 0;
    double error = 0;
    LeafState state = LeafState::Wanted;  ///< Transparent / Culled cut it off
    bool wantsRefinement = false;
    int wantedLevel = 0;  ///< finest level the ideal cut reaches in this subtree
    std::vector<std::uint32_t> children;  ///< candidate indices
};

class Selector {
public:
    Selector(const brick::BrickStoreReader& store, const SelectionRequest& r)
        : store_(store), r_(r), view_(ViewVolume::of(*r.display, *r.scene, r.tiles)) {
        const auto& m = store.metadata();
        camera_ = r.scene->camera ? &*r.scene->camera : nullptr;
        biasScale_ = std::exp2(r.scene->quality.lodBias);
        const RenderMode mode = r.scene->mode;
        if (mode == RenderMode::Dvr) {
            if (r.transferFunction.points().empty())
                throw std::invalid_argument("DVR working set needs a transfer function");
            r.transferFunction.opaqueRange(opaqueLo_, opaqueHi_);
            valueCull_ = true;
        } else if (mode == RenderMode::Iso) {
            opaqueLo_ = r.scene->iso.value;  // the first sample at or above it hits
            opaqueHi_ = std::numeric_limits<double>::infinity();
            valueCull_ = true;
        } else if (mode == RenderMode::Endoscopy) {
            // The first crossing of the threshold lies where the field reaches it.
            opaqueLo_ = r.scene->foreground.threshold;
            opaqueHi_ = std::numeric_limits<double>::infinity();
            valueCull_ = true;
        }
        const std::size_t voxels = store.layout().voxelsPerBrick();
        for (int c = 0; c < brick::kChannelCount; ++c)
            if (r.channels.needs(Channel(c)))
                channelBytes_[std::size_t(c)] = voxels * brick::channelElementSize(m, Channel(c));
    }

    WorkingSet run() {
        build(store_.rootIndex());
        fill();
        return collect();
    }

private:
    std::uint64_t nodeBytes() const {
        std::uint64_t s = 0;
        for (auto b : channelBytes_) s += b;
        return s;
    }

    bool transparent(const brick::NodeRecord& n) const {
        if (!valueCull_) return false;
        const auto& m = store_.metadata();
        const double a = m.realValue(n.minValue), b = m.realValue(n.maxValue);
        return std::max(a, b) < opaqueLo_ || std::min(a, b) > opaqueHi_;
    }

    /// The ideal cut below node: refinement by the display rule, culling by view and values.
    std::uint32_t build(std::uint32_t node) {
        const brick::NodeRecord& n = store_.nodes()[node];
        const auto index = std::uint32_t(cands_.size());
        cands_.push_back({});
        Candidate c;
        c.node = node;
        c.level = n.level;
        const NodeBox box = nodeBox(store_, r_.scene->model, node);
        if (!view_.mayIntersect(box.corners)) {
            c.state = LeafState::Culled;
        } else if (transparent(n)) {
            c.state = LeafState::Transparent;
        } else {
            const double shown = finestResolutionMm(*r_.display, camera_, box.corners);
            c.error = box.voxelMm / (shown * biasScale_);
            c.wantsRefinement = c.error > 1 && n.childMask != 0;
        }
        c.wantedLevel = c.level;
        if (c.wantsRefinement) {
            std::uint32_t child = n.firstChild;
            for (int bit = 0; bit < 8; ++bit) {
                if (!(n.childMask & (1u << bit))) continue;
                const std::uint32_t k = build(child++);
                c.children.push_back(k);
                if (cands_[k].state != LeafState::Culled &&
                    cands_[k].state != LeafState::Transparent)
                    c.wantedLevel = std::min(c.wantedLevel, cands_[k].wantedLevel);
            }
        }
        cands_[index] = std::move(c);
        return index;
    }

    bool kept(std::uint32_t k) const {
        return cands_[k].state != LeafState::Culled && cands_[k].state != LeafState::Transparent;
    }

    void fill() {
        refined_.assign(cands_.size(), false);
        resident_.assign(cands_.size(), false);
        resident_[0] = true;  // the root stays whatever the budget
        used_ = nodeBytes();
        auto lower = [&](std::uint32_t a, std::uint32_t b) {
            const Candidate &x = cands_[a], &y = cands_[b];
            if (x.level != y.level) return x.level < y.level;  // coarser levels first
            return x.error < y.error;
        };
        std::priority_queue<std::uint32_t, std::vector<std::uint32_t>, decltype(lower)> q(lower);
        if (kept(0) && cands_[0].wantsRefinement) q.push(0);
        while (!q.empty()) {
            const std::uint32_t k = q.top();
            q.pop();
            std::uint64_t cost = 0;
            for (std::uint32_t ch : cands_[k].children)
                if (kept(ch)) cost += nodeBytes();
            // All kept children or none: a partial refinement would leave the rest to a
            // parent that the caster no longer samples there.
            if (used_ + cost > r_.budgetBytes) continue;
            used_ += cost;
            refined_[k] = true;
            for (std::uint32_t ch : cands_[k].children) {
                if (!kept(ch)) continue;
                resident_[ch] = true;
                if (cands_[ch].wantsRefinement) q.push(ch);
            }
        }
    }

    WorkingSet collect() {
        WorkingSet ws;
        for (int c = 0; c < brick::kChannelCount; ++c) {
            std::uint64_t level0 = 0;
            for (const auto& n : store_.nodes()) level0 += n.level == 0;
            ws.fullResolutionBytes[std::size_t(c)] = level0 * channelBytes_[std::size_t(c)];
        }
        // Breadth first, so parents come before children and coarse levels lead.
        std::vector<std::uint32_t> frontier{0};
        while (!frontier.empty()) {
            std::vector<std::uint32_t> next;
            for (std::uint32_t k : frontier) {
                const Candidate& c = cands_[k];
                if (resident_[k]) {
                    ws.resident.push_back({c.node, c.level, !refined_[k]});
                    for (int ch = 0; ch < brick::kChannelCount; ++ch)
                        ws.residentBytes[std::size_t(ch)] += channelBytes_[std::size_t(ch)];
                }
                if (refined_[k]) {
                    next.insert(next.end(), c.children.begin(), c.children.end());
                    continue;
                }
                SelectionLeaf leaf{c.node, c.state, c.wantedLevel, c.error};
                if (c.state == LeafState::Wanted && c.wantsRefinement) {
                    leaf.state = LeafState::Ancestor;
                    ws.budgetLimited = true;
                }
                ws.leaves.push_back(leaf);
            }
            frontier = std::move(next);
        }
        return ws;
    }

    const brick::BrickStoreReader& store_;
    const SelectionRequest& r_;
    ViewVolume view_;
    const display::Camera* camera_ = nullptr;
    double biasScale_ = 1;
    bool valueCull_ = false;
    double opaqueLo_ = -std::numeric_limits<double>::infinity();
    double opaqueHi_ = std::numeric_limits<double>::infinity();
    std::array<std::uint64_t, brick::kChannelCount> channelBytes_{};
    std::vector<Candidate> cands_;
    std::vector<bool> refined_, resident_;
    std::uint64_t used_ = 0;
};

}  // namespace

WorkingSet selectWorkingSet(const brick::BrickStoreReader& store, const SelectionRequest& r) {
    if (!r.display || !r.scene)
        throw std::invalid_argument("working-set selection needs a display and a scene");
    return Selector(store, r).run();
}

}  // namespace lightbox::loader
