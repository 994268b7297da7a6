#include "lightbox/brick/StoreVerifier.h"

#include "lightbox/brick/SurfaceChannel.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <map>

namespace lightbox::brick {

namespace {
double loadValue(ScalarType t, const std::byte* p) {
    switch (t) {
    case ScalarType::UInt8: return static_cast<double>(std::to_integer<std::uint8_t>(*p));
    case ScalarType::Int16: {
        std::int16_t v;
        std::memcpy(&v, p, 2);
        return v;
    }
    case ScalarType::UInt16: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
    }
    case ScalarType::Float32: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
    }
    }
    return 0;
}

/// Whether two neighbours' surface planes agree on the layers they share across the face
/// towards +axis of the first; a label absent from a brick reads as +band (outside) there.
bool surfaceApronsAgree(const std::vector<std::byte>& mineRaw, const std::vector<std::byte>& theirRaw,
                        std::size_t voxels, int n, int axis) {
    SurfaceBlobView mine, theirs;
    if (!mineRaw.empty()) mine = viewSurfaceBlob(mineRaw, voxels);
    if (!theirRaw.empty()) theirs = viewSurfaceBlob(theirRaw, voxels);
    std::vector<std::uint16_t> ids(mine.labels);
    ids.insert(ids.end(), theirs.labels.begin(), theirs.labels.end());
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    constexpr std::int8_t outside = kSurfaceQuantSteps;
    for (const auto id : ids) {
        const auto a = mine.plane(id), t = theirs.plane(id);
        const auto at = [&](std::span<const std::int8_t> p, const int* q) {
            return p.empty() ? outside
                             : p[(static_cast<std::size_t>(q[2]) * n + q[1]) * n + q[0]];
        };
        const int o1 = (axis + 1) % 3, o2 = (axis + 2) % 3;
        for (int u = 0; u < n; ++u)
            for (int v = 0; v < n; ++v) {
                int pa[3], pb[3], qa[3], qb[3];
                pa[o1] = pb[o1] = qa[o1] = qb[o1] = u;
                pa[o2] = pb[o2] = qa[o2] = qb[o2] = v;
                pa[axis] = n - 1, pb[axis] = 1, qa[axis] = n - 2, qb[axis] = 0;
                if (at(a, pa) != at(t, pb) || at(a, qa) != at(t, qb)) return false;
            }
    }
    return true;
}

std::string nodeName(const NodeRecord& n) {
    return "brick L" + std::to_string(n.level) + " (" + std::to_string(n.brick[0]) + "," +
           std::to_string(n.brick[1]) + "," + std::to_string(n.brick[2]) + ")";
}
}  // namespace

VerifyReport verifyStore(const BrickStoreReader& reader,
                         const std::function<void(std::size_t, std::size_t)>& progress) {
    VerifyReport report;
    const auto& m = reader.metadata();
    const auto nodes = reader.nodes();
    const int n = reader.layout().brickSize() + 2 * static_cast<int>(kApron);
    const std::size_t es = bytesPerVoxel(m.scalarType);
    const bool present[kChannelCount] = {true, m.hasGradient, m.hasLabels, m.hasSurfaces};
    const std::size_t esOf[kChannelCount] = {es, 4, 2, 1};
    const std::size_t voxels = reader.layout().voxelsPerBrick();
    constexpr int kSurface = static_cast<int>(Channel::Surface);

    // Each node's decoded channels, kept while a neighbour may still need them (+x, +y, +z).
    std::map<std::uint32_t, std::array<std::vector<std::byte>, kChannelCount>> decoded;
    std::vector<bool> seen(nodes.size(), false);
    // A node whose blob fails is reported once, when it is first decoded, and then skipped.
    auto decodeAll = [&](std::uint32_t i) -> const std::array<std::vector<std::byte>, kChannelCount>* {
        auto it = decoded.find(i);
        if (it != decoded.end()) return it->second[0].empty() ? nullptr : &it->second;
        std::array<std::vector<std::byte>, kChannelCount> d;
        bool sound = true;
        const bool first = !seen[i];
        seen[i] = true;
        for (int c = 0; c < kChannelCount; ++c) {
            if (!present[c]) continue;
            if (c == kSurface && nodes[i].channels[c].codec == Codec::Absent) continue;
            if (first) ++report.blobsChecked;
            try {
                d[c] = reader.decode(i, static_cast<Channel>(c));
                if (c == kSurface) viewSurfaceBlob(d[c], voxels);
            } catch (const StoreError& e) {
                if (first)
                    report.problems.push_back(nodeName(nodes[i]) + " channel " +
                                              std::to_string(c) + ": " + e.what());
                sound = false;
            }
        }
        if (!sound) d[0].clear();
        auto& slot = decoded.emplace(i, std::move(d)).first->second;
        return sound ? &slot : nullptr;
    };

    for (std::uint32_t i = 0; i < nodes.size(); ++i) {
        const auto& node = nodes[i];
        const auto* mine = decodeAll(i);
        ++report.nodesChecked;
        if (progress) progress(i + 1, nodes.size());
        if (!mine) continue;
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        const auto& s = (*mine)[0];
        for (std::size_t k = 0; k < s.size(); k += es) {
            const double v = loadValue(m.scalarType, s.data() + k);
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
        if (lo != node.minValue || hi != node.maxValue)
            report.problems.push_back(nodeName(node) + ": recorded min/max disagree with its voxels");
        // Faces towards +x, +y, +z: my apron layer n-1 is the neighbour's interior layer 1 and my
        // interior layer n-2 is its apron layer 0.
        for (int axis = 0; axis < 3; ++axis) {
            auto b = node.brick;
            ++b[axis];
            const auto j = reader.findNode(node.level, b[0], b[1], b[2]);
            if (!j) continue;
            const auto* theirs = decodeAll(*j);
            if (!theirs) continue;
            if (present[kSurface] && !surfaceApronsAgree((*mine)[kSurface], (*theirs)[kSurface],
                                                         voxels, n, axis))
                report.problems.push_back(nodeName(node) + ": surface apron disagrees with its +" +
                                          "xyz"[axis] + " neighbour");
            for (int c = 0; c < kChannelCount; ++c) {
                if (!present[c] || c == kSurface) continue;
                const auto& a = (*mine)[c];
                const auto& t = (*theirs)[c];
                const std::size_t e = esOf[c];
                bool same = true;
                for (int u = 0; u < n && same; ++u)
                    for (int v = 0; v < n && same; ++v) {
                        int pa[3], pb[3], qa[3], qb[3];
                        const int o1 = (axis + 1) % 3, o2 = (axis + 2) % 3;
                        pa[o1] = pb[o1] = qa[o1] = qb[o1] = u;
                        pa[o2] = pb[o2] = qa[o2] = qb[o2] = v;
                        pa[axis] = n - 1, pb[axis] = 1, qa[axis] = n - 2, qb[axis] = 0;
                        auto off = [&](const int* p) {
                            return ((static_cast<std::size_t>(p[2]) * n + p[1]) * n + p[0]) * e;
                        };
                        same = std::memcmp(&a[off(pa)], &t[off(pb)], e) == 0 &&
                               std::memcmp(&a[off(qa)], &t[off(qb)], e) == 0;
                    }
                if (!same)
                    report.problems.push_back(nodeName(node) + ": apron of channel " +
                                              std::to_string(c) + " disagrees with its +" +
                                              "xyz"[axis] + " neighbour");
            }
        }
        // Nodes come level by level in Morton order: anything far behind is no longer needed.
        while (!decoded.empty() && decoded.begin()->first + 4096 < i) decoded.erase(decoded.begin());
    }
    return report;
}

void decodeLevel(const BrickStoreReader& reader, int level, Channel channel,
                 const std::function<void(std::int64_t, std::int64_t, std::span<const std::byte>)>&
                     sink) {
    const auto& lv = reader.layout().level(level);
    const int B = reader.layout().brickSize();
    const int n = B + 2 * static_cast<int>(kApron);
    const std::size_t es = channelElementSize(reader.metadata(), channel);
    const auto& d = lv.dims;
    std::vector<std::byte> slab;
    std::vector<std::byte> brick;
    for (std::int64_t bz = 0; bz < lv.grid[2]; ++bz) {
        const std::int64_t z0 = bz * B, count = std::min<std::int64_t>(B, d[2] - z0);
        slab.assign(static_cast<std::size_t>(d[0] * d[1] * count) * es, std::byte{0});
        for (std::int64_t by = 0; by < lv.grid[1]; ++by)
            for (std::int64_t bx = 0; bx < lv.grid[0]; ++bx) {
                const auto idx = reader.findNode(level, static_cast<std::uint32_t>(bx),
                                                 static_cast<std::uint32_t>(by),
                                                 static_cast<std::uint32_t>(bz));
                if (!idx) throw StoreError("octree lacks a brick of level " + std::to_string(level));
                brick.resize(reader.nodes()[*idx].channels[static_cast<int>(channel)].rawSize);
                reader.decode(*idx, channel, brick);
                const std::int64_t nx = std::min<std::int64_t>(B, d[0] - bx * B);
                const std::int64_t ny = std::min<std::int64_t>(B, d[1] - by * B);
                for (std::int64_t z = 0; z < count; ++z)
                    for (std::int64_t y = 0; y < ny; ++y) {
                        const std::byte* src =
                            brick.data() + (((z + 1) * n + y + 1) * n + 1) * static_cast<std::int64_t>(es);
                        std::byte* dst = slab.data() +
                                         ((z * d[1] + by * B + y) * d[0] + bx * B) * static_cast<std::int64_t>(es);
                        std::memcpy(dst, src, static_cast<std::size_t>(nx) * es);
                    }
            }
        sink(z0, count, slab);
    }
}

}  // namespace lightbox::brick
