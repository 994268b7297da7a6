/// @brief Dense level-0 sampling and decoding a brick store's finest level into memory.
#include "lightbox/raycast/DenseVolume.h"

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/brick/SurfaceChannel.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

namespace lightbox::raycast {

namespace {

std::size_t linearIndex(const brick::Index3& d, std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<std::size_t>((k * d[1] + j) * d[0] + i);
}

std::int64_t clampIndex(std::int64_t i, std::int64_t n) {
    return std::clamp<std::int64_t>(i, 0, n - 1);
}

template <typename T>
double loadStored(const std::byte* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return static_cast<double>(v);
}

// Calls visit(src, dst) for every voxel of a level-0 brick inside the volume: src indexes the
// decoded brick (with its apron), dst the dense volume.
template <class Visit>
void forEachBrickVoxel(const brick::BrickStoreReader& store, const brick::NodeRecord& node,
                       const brick::Index3& d, Visit visit) {
    const int b = store.layout().brickSize();
    const std::size_t side = std::size_t(b) + 2 * brick::kApron;
    const std::int64_t x0 = std::int64_t(node.brick[0]) * b;
    const std::int64_t y0 = std::int64_t(node.brick[1]) * b;
    const std::int64_t z0 = std::int64_t(node.brick[2]) * b;
    for (int k = 0; k < b && z0 + k < d[2]; ++k)
        for (int j = 0; j < b && y0 + j < d[1]; ++j)
            for (int i = 0; i < b && x0 + i < d[0]; ++i)
                visit((std::size_t(k + brick::kApron) * side + std::size_t(j + brick::kApron)) *
                              side +
                          std::size_t(i + brick::kApron),
                      linearIndex(d, x0 + i, y0 + j, z0 + k));
}

// The surface channel's level-0 distances of the named labels, dense.
void loadSurfaces(const brick::BrickStoreReader& store, const std::vector<std::uint32_t>& ids,
                  DenseVolume& out) {
    const auto& meta = store.metadata();
    if (!meta.hasSurfaces)
        throw brick::StoreError("the store has no surface channel (ingest with --labels)");
    const auto& d = out.geometry.dims;
    const auto& sp = out.geometry.spacing;
    const double mmPerVoxel = std::min({sp[0], sp[1], sp[2]});
    std::vector<float> plane(store.layout().voxelsPerBrick());
    for (std::uint32_t id : ids) {
        if (std::find(meta.surfaceLabels.begin(), meta.surfaceLabels.end(), id) ==
            meta.surfaceLabels.end())
            throw brick::StoreError("the store has no surface for label " + std::to_string(id));
        DenseVolume::LabelDistanceField f;
        f.label = static_cast<std::uint16_t>(id);
        f.distanceMm.assign(out.values.size(), float(brick::kSurfaceBandVoxels * mmPerVoxel));
        for (std::uint32_t n = 0; n < store.nodes().size(); ++n) {
            const auto& node = store.nodes()[n];
            if (node.level != 0 || !store.labelSurface(n, id, plane)) continue;
            forEachBrickVoxel(store, node, d, [&](std::size_t src, std::size_t dst) {
                f.distanceMm[dst] = float(plane[src] * mmPerVoxel);
            });
        }
        out.labelDistances.push_back(std::move(f));
    }
}

}  // namespace

float DenseVolume::at(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const auto& d = geometry.dims;
    return values[linearIndex(d, clampIndex(i, d[0]), clampIndex(j, d[1]), clampIndex(k, d[2]))];
}

std::uint16_t DenseVolume::labelAt(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const auto& d = geometry.dims;
    if (labels.empty() || i < 0 || j < 0 || k < 0 || i >= d[0] || j >= d[1] || k >= d[2])
        return 0;
    return labels[linearIndex(d, i, j, k)];
}

double sampleTrilinear(const brick::Index3& d, const float* field, Vec3 p) {
    // Clamp to the outer voxel centres first: that is CLAMP_TO_EDGE, and it keeps floor()
    // finite for far-away points.
    const double x = std::clamp(p.x, 0.0, double(d[0] - 1));
    const double y = std::clamp(p.y, 0.0, double(d[1] - 1));
    const double z = std::clamp(p.z, 0.0, double(d[2] - 1));
    const auto i = static_cast<std::int64_t>(std::floor(x));
    const auto j = static_cast<std::int64_t>(std::floor(y));
    const auto k = static_cast<std::int64_t>(std::floor(z));
    const double fx = x - i, fy = y - j, fz = z - k;
    auto at = [&](std::int64_t a, std::int64_t b, std::int64_t c) {
        return double(field[linearIndex(d, clampIndex(a, d[0]), clampIndex(b, d[1]),
                                        clampIndex(c, d[2]))]);
    };
    auto lerp = [](double a, double b, double t) { return a + t * (b - a); };
    const double c00 = lerp(at(i, j, k), at(i + 1, j, k), fx);
    const double c10 = lerp(at(i, j + 1, k), at(i + 1, j + 1, k), fx);
    const double c01 = lerp(at(i, j, k + 1), at(i + 1, j, k + 1), fx);
    const double c11 = lerp(at(i, j + 1, k + 1), at(i + 1, j + 1, k + 1), fx);
    return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
}

double sampleTrilinear(const DenseVolume& v, Vec3 p) {
    return sampleTrilinear(v.geometry.dims, v.values.data(), p);
}

Vec3 gradientVoxel(const DenseVolume& v, Vec3 p) {
    const double h = 0.5;
    return {sampleTrilinear(v, p + Vec3{h, 0, 0}) - sampleTrilinear(v, p - Vec3{h, 0, 0}),
            sampleTrilinear(v, p + Vec3{0, h, 0}) - sampleTrilinear(v, p - Vec3{0, h, 0}),
            sampleTrilinear(v, p + Vec3{0, 0, h}) - sampleTrilinear(v, p - Vec3{0, 0, h})};
}

Vec3 sampleStoredGradient(const DenseVolume& v, Vec3 p) {
    if (v.gradients.empty()) return {0, 0, 0};
    const auto& d = v.geometry.dims;
    const double x = std::clamp(p.x, 0.0, double(d[0] - 1));
    const double y = std::clamp(p.y, 0.0, double(d[1] - 1));
    const double z = std::clamp(p.z, 0.0, double(d[2] - 1));
    const auto i = static_cast<std::int64_t>(std::floor(x));
    const auto j = static_cast<std::int64_t>(std::floor(y));
    const auto k = static_cast<std::int64_t>(std::floor(z));
    const double f[3] = {x - i, y - j, z - k};
    Vec3 sum{0, 0, 0};
    double wSum = 0, weight = 0;
    for (int c = 0; c < 8; ++c) {
        const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
        const double w = (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]);
        const auto& g = v.gradients[linearIndex(d, clampIndex(i + dx, d[0]),
                                                clampIndex(j + dy, d[1]),
                                                clampIndex(k + dz, d[2]))];
        // Flat samples (w <= 0) carry no direction.
        if (g[3] <= 0) continue;
        sum = sum + Vec3{g[0] / 127.0, g[1] / 127.0, g[2] / 127.0} * w;
        wSum += w * g[3];
        weight += w;
    }
    if (!(weight > 0)) return {0, 0, 0};
    // |g| = 2^((w - 64) / 4) units per mm (FORMAT.md), from the filtered log magnitude.
    const double magnitude = std::exp2((wSum / weight - 64.0) / 4.0);
    const double len = length(sum);
    return len > 0 ? sum * (magnitude / len) : Vec3{0, 0, 0};
}

std::uint16_t sampleLabel(const DenseVolume& v, Vec3 p) {
    if (!(std::abs(p.x) < 1e15 && std::abs(p.y) < 1e15 && std::abs(p.z) < 1e15)) return 0;
    return v.labelAt(static_cast<std::int64_t>(std::floor(p.x + 0.5)),
                     static_cast<std::int64_t>(std::floor(p.y + 0.5)),
                     static_cast<std::int64_t>(std::floor(p.z + 0.5)));
}

DenseVolume loadLevel0(const brick::BrickStoreReader& store, bool withLabels,
                       bool withGradients, const std::vector<std::uint32_t>& surfaceLabels) {
    const auto& meta = store.metadata();
    DenseVolume out;
    out.geometry = meta.geometry;
    const auto& d = out.geometry.dims;
    out.values.assign(static_cast<std::size_t>(d[0] * d[1] * d[2]), 0.0f);
    const bool labels = withLabels && meta.hasLabels;
    if (labels) out.labels.assign(out.values.size(), 0);
    const bool gradients = withGradients && meta.hasGradient;
    if (gradients) out.gradients.assign(out.values.size(), {0, 0, 0, 0});
    std::vector<std::byte> rawGradients;
    const std::size_t es = brick::channelElementSize(meta, brick::Channel::Scalar);
    std::vector<std::byte> raw;
    std::vector<std::byte> rawLabels;
    for (std::uint32_t n = 0; n < store.nodes().size(); ++n) {
        const auto& node = store.nodes()[n];
        if (node.level != 0) continue;
        raw.resize(store.layout().voxelsPerBrick() * es);
        store.decode(n, brick::Channel::Scalar, raw);
        const bool nodeLabels =
            labels && node.channels[int(brick::Channel::Label)].codec != brick::Codec::Absent;
        if (nodeLabels) {
            rawLabels.resize(store.layout().voxelsPerBrick() * sizeof(std::uint16_t));
            store.decode(n, brick::Channel::Label, rawLabels);
        }
        const auto gradientCodec = node.channels[int(brick::Channel::Gradient)].codec;
        const bool nodeGradients = gradients && gradientCodec != brick::Codec::Absent;
        if (nodeGradients) {
            rawGradients.resize(store.layout().voxelsPerBrick() * 4);
            store.decode(n, brick::Channel::Gradient, rawGradients);
        }
        forEachBrickVoxel(store, node, d, [&](std::size_t src, std::size_t dst) {
            const std::byte* p = raw.data() + src * es;
            double stored = 0;
            switch (meta.scalarType) {
            case brick::ScalarType::UInt8: stored = loadStored<std::uint8_t>(p); break;
            case brick::ScalarType::Int16: stored = loadStored<std::int16_t>(p); break;
            case brick::ScalarType::UInt16: stored = loadStored<std::uint16_t>(p); break;
            case brick::ScalarType::Float32: stored = loadStored<float>(p); break;
            }
            out.values[dst] = static_cast<float>(meta.realValue(stored));
            if (nodeGradients)
                std::memcpy(out.gradients[dst].data(), rawGradients.data() + src * 4, 4);
            if (nodeLabels) {
                std::uint16_t l;
                std::memcpy(&l, rawLabels.data() + src * 2, 2);
                out.labels[dst] = l;
            }
        });
    }
    if (!surfaceLabels.empty()) loadSurfaces(store, surfaceLabels, out);
    return out;
}

}  // namespace lightbox::raycast
