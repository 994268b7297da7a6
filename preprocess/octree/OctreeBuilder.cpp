#include "octree/OctreeBuilder.h"

#include "lightbox/brick/BrickStoreWriter.h"
#include "lightbox/brick/SurfaceChannel.h"
#include "octree/LevelDownsample.h"
#include "octree/SobelGradient.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

namespace lightbox::octree {

using namespace lightbox::brick;

namespace {

/// One z-slice of a level. Buffers are left uninitialised: every byte is written before use,
/// and zero-filling 512 KiB per slice showed up in profiles.
struct Slice {
    std::unique_ptr<std::byte[]> scalar;
    std::unique_ptr<std::uint16_t[]> label;
};
using SliceRef = std::shared_ptr<const Slice>;

struct BrickResult {
    NodeRecord node;
    std::array<EncodedBlob, kChannelCount> blobs;
};

/// Histogram bin of a stored value: exact for 8/16-bit types, order-preserving for float.
inline std::uint32_t fineBin(ScalarType t, const std::byte* p) {
    switch (t) {
    case ScalarType::UInt8: return static_cast<std::uint32_t>(*reinterpret_cast<const std::uint8_t*>(p));
    case ScalarType::Int16: {
        std::int16_t v;
        std::memcpy(&v, p, 2);
        return static_cast<std::uint32_t>(v + 32768);
    }
    case ScalarType::UInt16: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
    }
    case ScalarType::Float32: {
        std::uint32_t u;
        std::memcpy(&u, p, 4);
        u = (u & 0x80000000u) ? ~u : (u | 0x80000000u);
        return u >> 16;
    }
    }
    return 0;
}

/// Representative stored value of a fine bin (its lower edge for float).
double fineBinValue(ScalarType t, std::uint32_t bin) {
    switch (t) {
    case ScalarType::UInt8:
    case ScalarType::UInt16: return bin;
    case ScalarType::Int16: return static_cast<double>(bin) - 32768.0;
    case ScalarType::Float32: {
        std::uint32_t u = bin << 16;
        u = (u & 0x80000000u) ? (u & 0x7fffffffu) : ~u;
        float f;
        std::memcpy(&f, &u, 4);
        return f;
    }
    }
    return 0;
}

template <typename T>
void gatherFloat(const std::vector<SliceRef>& slab, int slabFirst, std::int64_t nx,
                 const std::vector<std::int64_t>& xs, const std::vector<std::int64_t>& ys, int nz,
                 float* out) {
    for (int z = 0; z < nz; ++z) {
        const auto* s = reinterpret_cast<const T*>(slab[slabFirst + z]->scalar.get());
        for (std::size_t y = 0; y < ys.size(); ++y) {
            const T* row = s + ys[y] * nx;
            for (std::size_t x = 0; x < xs.size(); ++x) *out++ = static_cast<float>(row[xs[x]]);
        }
    }
}

/// Gathers a brick's scalar samples with their apron, and takes their range and (at level 0)
/// the histogram of its interior, in the source type: one pass, no per-voxel type dispatch.
struct ScalarPass {
    const std::vector<SliceRef>& slab;
    const Index3& dims;
    const std::vector<std::int64_t>& xs;
    const std::vector<std::int64_t>& ys;
    int n, B;
    std::array<std::uint32_t, 3> brick;
    std::vector<std::uint64_t>* histogram;
    double lo = 0, hi = 0;

    template <typename T>
    void run(std::byte* outBytes) {
        T* out = reinterpret_cast<T*>(outBytes);
        T vmin = std::numeric_limits<T>::max(), vmax = std::numeric_limits<T>::lowest();
        const bool contiguous = xs.back() - xs.front() == n - 1;
        for (int z = 0; z < n; ++z) {
            const T* sl = reinterpret_cast<const T*>(slab[z + kSobelRadius]->scalar.get());
            for (int y = 0; y < n; ++y, out += n) {
                const T* row = sl + ys[y] * dims[0];
                if (contiguous)
                    std::memcpy(out, row + xs[0], sizeof(T) * static_cast<std::size_t>(n));
                else
                    for (int x = 0; x < n; ++x) out[x] = row[xs[x]];
                for (int x = 0; x < n; ++x) {
                    vmin = std::min(vmin, out[x]);
                    vmax = std::max(vmax, out[x]);
                }
                // Each voxel is counted once: by the brick whose interior holds it.
                if (histogram && z >= 1 && z <= B && y >= 1 && y <= B &&
                    std::int64_t{brick[2]} * B + z - 1 < dims[2] &&
                    std::int64_t{brick[1]} * B + y - 1 < dims[1]) {
                    const int xe = static_cast<int>(
                        std::min<std::int64_t>(B, dims[0] - std::int64_t{brick[0]} * B));
                    auto& h = *histogram;
                    for (int x = 1; x <= xe; ++x) {
                        if constexpr (std::is_same_v<T, float>)
                            ++h[fineBin(ScalarType::Float32, reinterpret_cast<const std::byte*>(out + x))];
                        else if constexpr (std::is_same_v<T, std::int16_t>)
                            ++h[static_cast<std::uint32_t>(out[x] + 32768)];
                        else
                            ++h[out[x]];
                    }
                }
            }
        }
        lo = static_cast<double>(vmin);
        hi = static_cast<double>(vmax);
    }
};

struct Scratch {
    std::vector<std::byte> scalar;
    std::vector<float> field, gradient;
    std::vector<std::int8_t> packed;
    std::vector<std::uint16_t> label;
    std::vector<std::uint64_t> histogram;
    std::vector<std::int8_t> surfacePlanes;
    std::vector<std::uint16_t> surfaceIds;
};

class Builder {
public:
    Builder(volume::VolumeSource& src, volume::LabelSource* labels, const std::filesystem::path& out,
            const OctreeBuildOptions& opt, const SurfaceSource* surfaces)
        : src_(src), labels_(labels), surfaces_(surfaces), opt_(opt), info_(src.info()),
          layout_(info_.geometry.dims, opt.brickSize),
          bpv_(bytesPerVoxel(info_.scalarType)), writer_(out, opt.brickSize),
          histograms_([] { return std::vector<std::uint64_t>(); }) {}

    BuildSummary run();

private:
    struct LevelState {
        VolumeGeometry geometry;
        std::deque<SliceRef> window;
        std::int64_t windowFirstZ = 0;
        std::int64_t received = 0;
        std::int64_t nextRowZ0 = 0;
        SliceRef pendingEven;
    };
    struct Row {
        std::unique_ptr<tbb::task_group> group;
    };

    void pushSlice(int level, SliceRef slice);
    void emitReadyRows(int level);
    void submitRow(int level, std::int64_t z0);
    BrickResult buildBrick(int level, const std::vector<SliceRef>& slab, std::uint32_t bx,
                           std::uint32_t by, std::uint32_t bz);
    void complete(std::uint64_t seq, BrickResult&& r);
    void waitOldestRow();

    volume::VolumeSource& src_;
    volume::LabelSource* labels_;
    const SurfaceSource* surfaces_;
    const OctreeBuildOptions& opt_;
    const volume::VolumeInfo info_;
    const OctreeLayout layout_;
    const std::size_t bpv_;
    BrickStoreWriter writer_;
    std::vector<LevelState> levels_;
    std::deque<Row> rows_;
    int rowsInFlight_ = 2;
    std::uint64_t nextSeq_ = 0;

    std::mutex commitMutex_;  // orders blobs in the file by submission, whatever thread finishes
    std::map<std::uint64_t, BrickResult> ready_;
    std::uint64_t nextToWrite_ = 0;
    std::int64_t bricksDone_ = 0, constantBlobs_ = 0;
    double storedMin_ = std::numeric_limits<double>::infinity();
    double storedMax_ = -std::numeric_limits<double>::infinity();

    tbb::enumerable_thread_specific<std::vector<std::uint64_t>> histograms_;
    tbb::enumerable_thread_specific<Scratch> scratch_;
    std::unique_ptr<tbb::global_control> parallelism_;
    std::unique_ptr<tbb::task_arena> arena_;
};

void Builder::pushSlice(int level, SliceRef slice) {
    LevelState& st = levels_[level];
    const auto& dims = st.geometry.dims;
    const std::int64_t z = st.received++;
    st.window.push_back(slice);
    if (level < layout_.topLevel()) {
        const bool last = z == dims[2] - 1;
        if (z % 2 == 0 && !last) {
            st.pendingEven = slice;
        } else {
            const Slice* a = z % 2 == 0 ? slice.get() : st.pendingEven.get();
            const Slice* b = z % 2 == 0 ? nullptr : slice.get();
            const auto& nd = levels_[level + 1].geometry.dims;
            auto down = std::make_shared<Slice>();
            down->scalar.reset(new std::byte[static_cast<std::size_t>(nd[0] * nd[1]) * bpv_]);
            // Split by output rows: on the main thread this reduction is the pipeline's serial part.
            arena_->execute([&] {
                tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nd[1], 32), [&](const auto& r) {
                    downsampleScalarSlice(info_.scalarType, a->scalar.get(),
                                          b ? b->scalar.get() : nullptr, dims[0], dims[1],
                                          down->scalar.get(), r.begin(), r.end());
                });
            });
            if (labels_) {
                down->label.reset(new std::uint16_t[static_cast<std::size_t>(nd[0] * nd[1])]);
                downsampleLabelSlice(a->label.get(), b ? b->label.get() : nullptr, dims[0],
                                     dims[1], down->label.get());
            }
            st.pendingEven.reset();
            pushSlice(level + 1, std::move(down));
        }
    }
    emitReadyRows(level);
}

void Builder::emitReadyRows(int level) {
    LevelState& st = levels_[level];
    const std::int64_t nz = st.geometry.dims[2];
    const int B = layout_.brickSize();
    while (st.nextRowZ0 < nz) {
        // The row's apron and the Sobel margin reach kSobelRadius + 1 slices past it.
        const std::int64_t need = std::min<std::int64_t>(st.nextRowZ0 + B + kSobelRadius, nz - 1);
        if (st.received - 1 < need) break;
        submitRow(level, st.nextRowZ0);
        st.nextRowZ0 += B;
        while (!st.window.empty() && st.windowFirstZ < st.nextRowZ0 - 1 - kSobelRadius) {
            st.window.pop_front();
            ++st.windowFirstZ;
        }
    }
}

void Builder::submitRow(int level, std::int64_t z0) {
    LevelState& st = levels_[level];
    const int B = layout_.brickSize();
    const std::int64_t nz = st.geometry.dims[2];
    const int margin = 1 + kSobelRadius;
    auto slab = std::make_shared<std::vector<SliceRef>>();
    for (std::int64_t k = 0; k < B + 2 * margin; ++k) {
        const std::int64_t z = std::clamp<std::int64_t>(z0 - margin + k, 0, nz - 1);
        slab->push_back(st.window.at(static_cast<std::size_t>(z - st.windowFirstZ)));
    }
    while (static_cast<int>(rows_.size()) >= rowsInFlight_) waitOldestRow();
    Row row;
    row.group = std::make_unique<tbb::task_group>();
    const auto& grid = layout_.level(level).grid;
    const auto bz = static_cast<std::uint32_t>(z0 / B);
    for (std::uint32_t by = 0; by < grid[1]; ++by)
        for (std::uint32_t bx = 0; bx < grid[0]; ++bx) {
            const std::uint64_t seq = nextSeq_++;
            arena_->execute([&] {
                row.group->run([this, level, slab, bx, by, bz, seq] {
                    complete(seq, buildBrick(level, *slab, bx, by, bz));
                });
            });
        }
    rows_.push_back(std::move(row));
}

void Builder::waitOldestRow() {
    auto& g = *rows_.front().group;
    arena_->execute([&] { g.wait(); });
    rows_.pop_front();
}

void Builder::complete(std::uint64_t seq, BrickResult&& r) {
    std::lock_guard lock(commitMutex_);
    ready_.emplace(seq, std::move(r));
    for (auto it = ready_.begin(); it != ready_.end() && it->first == nextToWrite_;
         it = ready_.erase(it), ++nextToWrite_) {
        auto& res = it->second;
        for (const auto& b : res.blobs) constantBlobs_ += b.record.codec == Codec::Constant;
        storedMin_ = std::min(storedMin_, res.node.minValue);
        storedMax_ = std::max(storedMax_, res.node.maxValue);
        writer_.addNode(res.node, std::move(res.blobs));
        ++bricksDone_;
    }
}

BrickResult Builder::buildBrick(int level, const std::vector<SliceRef>& slab, std::uint32_t bx,
                                std::uint32_t by, std::uint32_t bz) {
    const auto& dims = levels_[level].geometry.dims;
    const int B = layout_.brickSize();
    const int n = B + 2;  // brick with apron
    const int margin = 1 + kSobelRadius;
    Scratch& s = scratch_.local();
    const auto clampIndex = [](std::int64_t v, std::int64_t size) {
        return std::clamp<std::int64_t>(v, 0, size - 1);
    };
    std::vector<std::int64_t> xs(n), ys(n);
    for (int k = 0; k < n; ++k) {
        xs[k] = clampIndex(std::int64_t{bx} * B - 1 + k, dims[0]);
        ys[k] = clampIndex(std::int64_t{by} * B - 1 + k, dims[1]);
    }

    BrickResult r;
    r.node.level = static_cast<std::uint8_t>(level);
    r.node.brick = {bx, by, bz};

    // Scalar channel at source precision; the apron replicates the volume edge.
    const std::size_t voxels = static_cast<std::size_t>(n) * n * n;
    s.scalar.resize(voxels * bpv_);
    auto& hist = histograms_.local();
    if (hist.empty()) hist.assign(65536, 0);
    ScalarPass pass{slab, dims, xs, ys, n, B, {bx, by, bz}, level == 0 ? &hist : nullptr};
    switch (info_.scalarType) {
    case ScalarType::UInt8: pass.run<std::uint8_t>(s.scalar.data()); break;
    case ScalarType::Int16: pass.run<std::int16_t>(s.scalar.data()); break;
    case ScalarType::UInt16: pass.run<std::uint16_t>(s.scalar.data()); break;
    case ScalarType::Float32: pass.run<float>(s.scalar.data()); break;
    }
    r.node.minValue = pass.lo;
    r.node.maxValue = pass.hi;
    r.blobs[0] = encodeBlob(s.scalar, bpv_, opt_.encoding);

    if (opt_.gradients) {
        const int g = n + 2 * kSobelRadius;
        std::vector<std::int64_t> gx(g), gy(g);
        for (int k = 0; k < g; ++k) {
            gx[k] = clampIndex(std::int64_t{bx} * B - margin + k, dims[0]);
            gy[k] = clampIndex(std::int64_t{by} * B - margin + k, dims[1]);
        }
        s.field.resize(static_cast<std::size_t>(g) * g * g);
        switch (info_.scalarType) {
        case ScalarType::UInt8: gatherFloat<std::uint8_t>(slab, 0, dims[0], gx, gy, g, s.field.data()); break;
        case ScalarType::Int16: gatherFloat<std::int16_t>(slab, 0, dims[0], gx, gy, g, s.field.data()); break;
        case ScalarType::UInt16: gatherFloat<std::uint16_t>(slab, 0, dims[0], gx, gy, g, s.field.data()); break;
        case ScalarType::Float32: gatherFloat<float>(slab, 0, dims[0], gx, gy, g, s.field.data()); break;
        }
        s.gradient.resize(voxels * 3);
        const Vec3d spacing = levels_[level].geometry.spacing;
        // Real units per mm: the rescale slope scales every derivative.
        const double slope = info_.rescaleSlope;
        sobelGradient(s.field, n, {spacing[0] / slope, spacing[1] / slope, spacing[2] / slope},
                      s.gradient);
        s.packed.resize(voxels * 4);
        r.node.gradientMax = encodeGradients(s.gradient, s.packed);
        r.blobs[1] = encodeBlob(std::as_bytes(std::span(s.packed)), 4, opt_.gradientEncoding);
    }

    if (labels_) {
        s.label.resize(voxels);
        std::uint16_t* lo16 = s.label.data();
        for (int z = 0; z < n; ++z) {
            const std::uint16_t* sl = slab[z + kSobelRadius]->label.get();
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) *lo16++ = sl[ys[y] * dims[0] + xs[x]];
        }
        r.blobs[2] = encodeBlob(std::as_bytes(std::span(s.label)), 2, opt_.encoding);
    }

    if (surfaces_) {
        // Samples of the field itself, also outside the volume (no clamp): neighbours' aprons
        // agree, and an object cut by the volume's edge closes on the edge's voxel faces.
        const Index3 first{std::int64_t{bx} * B - 1, std::int64_t{by} * B - 1,
                           std::int64_t{bz} * B - 1};
        const auto& ids = surfaces_->labels();
        s.surfaceIds.clear();
        s.surfacePlanes.resize(voxels * std::min(ids.size(), kMaxSurfaceLabelsPerBrick));
        for (std::size_t j = 0; j < ids.size(); ++j) {
            if (s.surfaceIds.size() == kMaxSurfaceLabelsPerBrick)
                throw volume::InputError("more than " + std::to_string(kMaxSurfaceLabelsPerBrick) +
                                         " label surfaces meet one brick");
            if (surfaces_->sampleBrick(j, level, first, n,
                                       s.surfacePlanes.data() + s.surfaceIds.size() * voxels))
                s.surfaceIds.push_back(ids[j]);
        }
        if (!s.surfaceIds.empty()) {
            const auto raw = packSurfaceBlob(
                s.surfaceIds, std::span(s.surfacePlanes).first(s.surfaceIds.size() * voxels), voxels);
            r.blobs[3] = encodeBlob(raw, 1, {opt_.encoding.zstdLevel, false});
        }
    }
    return r;
}

BuildSummary Builder::run() {
    const auto& g0 = info_.geometry;
    if (labels_) {
        const auto& lg = labels_->geometry();
        if (lg.dims != g0.dims)
            throw volume::InputError("label volume is " + std::to_string(lg.dims[0]) + "x" +
                                     std::to_string(lg.dims[1]) + "x" + std::to_string(lg.dims[2]) +
                                     ", the scalar volume " + std::to_string(g0.dims[0]) + "x" +
                                     std::to_string(g0.dims[1]) + "x" + std::to_string(g0.dims[2]));
    }
    if (!(info_.rescaleSlope != 0.0) || !std::isfinite(info_.rescaleSlope))
        throw volume::InputError("rescale slope must be finite and non-zero");
    const int threads = opt_.threads > 0 ? opt_.threads
                                         : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    // No slot reserved for this thread: it reads and downsamples while `threads` workers build
    // bricks. TBB caps workers at cores - 1 unless told otherwise.
    parallelism_ = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads) + 1);
    arena_ = std::make_unique<tbb::task_arena>(threads, 0);

    if (opt_.memoryLimit > 0) {
        while (rowsInFlight_ > 1 &&
               estimateWorkingMemory(g0.dims, info_.scalarType, labels_, opt_.brickSize,
                                     rowsInFlight_, threads + 1) > opt_.memoryLimit)
            --rowsInFlight_;
        const auto need = estimateWorkingMemory(g0.dims, info_.scalarType, labels_,
                                                opt_.brickSize, rowsInFlight_, threads + 1);
        if (need > opt_.memoryLimit)
            throw volume::InputError("--memory-limit is too small for slices of this volume: needs " +
                                     std::to_string((need + (1 << 20) - 1) >> 20) + " MiB");
    }

    for (int l = 0; l < layout_.levelCount(); ++l) {
        LevelState st;
        st.geometry = layout_.levelGeometry(g0, l);
        levels_.push_back(std::move(st));
    }
    BuildProgress progress;
    progress.slicesTotal = g0.dims[2];
    for (int l = 0; l < layout_.levelCount(); ++l) progress.bricksTotal += layout_.level(l).brickCount();

    const std::size_t sliceVoxels = static_cast<std::size_t>(g0.dims[0] * g0.dims[1]);
    try {
        for (std::int64_t z = 0; z < g0.dims[2]; ++z) {
            auto slice = std::make_shared<Slice>();
            slice->scalar.reset(new std::byte[sliceVoxels * bpv_]);
            src_.readSlices(z, 1, slice->scalar.get());
            if (labels_) {
                slice->label.reset(new std::uint16_t[sliceVoxels]);
                labels_->readSlices(z, 1, slice->label.get());
            }
            if (info_.scalarType == ScalarType::Float32) {
                const float* f = reinterpret_cast<const float*>(slice->scalar.get());
                for (std::size_t i = 0; i < sliceVoxels; ++i)
                    if (!std::isfinite(f[i]))
                        throw volume::InputError("volume holds NaN or infinite values (slice " +
                                                 std::to_string(z) + ")");
            }
            pushSlice(0, std::move(slice));
            if (opt_.progress) {
                progress.slicesRead = z + 1;
                {
                    std::lock_guard lock(commitMutex_);
                    progress.bricksDone = bricksDone_;
                    progress.bytesWritten = writer_.bytesWritten();
                }
                opt_.progress(progress);
            }
        }
        while (!rows_.empty()) waitOldestRow();
    } catch (...) {
        for (auto& r : rows_) {
            r.group->cancel();
            try {
                arena_->execute([&] { r.group->wait(); });
            } catch (...) {
            }
        }
        throw;
    }

    StoreMetadata m;
    m.geometry = g0;
    m.scalarType = info_.scalarType;
    m.rescaleSlope = info_.rescaleSlope;
    m.rescaleIntercept = info_.rescaleIntercept;
    m.units = info_.units;
    m.modality = info_.modality;
    m.sourceFormat = info_.sourceFormat;
    m.description = info_.description;
    m.brickSize = opt_.brickSize;
    m.storedMin = storedMin_;
    m.storedMax = storedMax_;
    m.hasGradient = opt_.gradients;
    m.hasLabels = labels_ != nullptr;
    m.hasSurfaces = surfaces_ != nullptr;
    if (surfaces_) {
        m.surfaceOpeningVoxels = surfaces_->openingRadiusVoxels();
        m.surfaceLabels.assign(surfaces_->labels().begin(), surfaces_->labels().end());
    }
    m.createdBy = opt_.createdBy;
    if (labels_)
        for (const auto& [id, e] : labels_->labelTable()) m.labels.push_back({id, e.name, e.rgb});

    // Fold the fine per-value histogram into equal-width bins over the real value range.
    std::vector<std::uint64_t> fine(65536, 0);
    for (const auto& h : histograms_)
        for (std::size_t i = 0; i < h.size(); ++i) fine[i] += h[i];
    const double rlo = m.realValue(storedMin_), rhi = m.realValue(storedMax_);
    m.histogramMin = std::min(rlo, rhi);
    m.histogramMax = std::max(rlo, rhi);
    m.histogram.assign(static_cast<std::size_t>(std::max(1, opt_.histogramBins)), 0);
    const double width = (m.histogramMax - m.histogramMin) / static_cast<double>(m.histogram.size());
    for (std::uint32_t i = 0; i < fine.size(); ++i) {
        if (!fine[i]) continue;
        const double v = m.realValue(fineBinValue(info_.scalarType, i));
        std::size_t b = width > 0 ? static_cast<std::size_t>((v - m.histogramMin) / width) : 0;
        b = std::min(b, m.histogram.size() - 1);
        m.histogram[b] += fine[i];
    }

    writer_.commit(m);
    BuildSummary sum;
    sum.metadata = m;
    sum.bricks = bricksDone_;
    sum.constantBlobs = constantBlobs_;
    sum.sourceBytes = static_cast<std::uint64_t>(g0.voxelCount()) * bpv_;
    sum.storeBytes = writer_.bytesWritten();
    sum.estimatedWorkingMemory = estimateWorkingMemory(g0.dims, info_.scalarType, labels_,
                                                       opt_.brickSize, rowsInFlight_, threads + 1);
    return sum;
}

}  // namespace

std::uint64_t estimateWorkingMemory(const Index3& dims, ScalarType type, bool labels,
                                    int brickSize, int rowsInFlight, int threads) {
    const OctreeLayout layout(dims, brickSize);
    const std::uint64_t perVoxel = bytesPerVoxel(type) + (labels ? 2 : 0);
    const std::uint64_t slab = static_cast<std::uint64_t>(brickSize) + 2 * (1 + kSobelRadius);
    std::uint64_t total = 0;
    for (int l = 0; l < layout.levelCount(); ++l) {
        const auto& d = layout.level(l).dims;
        // The window plus the slabs rows in flight still hold, and the pending even slice.
        const std::uint64_t slices = slab + static_cast<std::uint64_t>(rowsInFlight) * brickSize + 1;
        total += slices * static_cast<std::uint64_t>(d[0] * d[1]) * perVoxel;
    }
    const std::uint64_t n = static_cast<std::uint64_t>(brickSize) + 2;
    const std::uint64_t g = n + 2 * kSobelRadius;
    // Per thread: float field, three Sobel passes, gradients, packed and compressed blobs.
    const std::uint64_t scratch = 4 * g * g * g * 6 + n * n * n * (12 + 4 + 2 * 8);
    // The writer's coalescing buffer, and blobs finished out of order waiting for their turn.
    const std::uint64_t writer = (8u << 20) + static_cast<std::uint64_t>(threads) * 4 * n * n * n * 8;
    return total + static_cast<std::uint64_t>(threads) * scratch + writer;
}

BuildSummary buildOctree(volume::VolumeSource& source, volume::LabelSource* labels,
                         const std::filesystem::path& store, const OctreeBuildOptions& options,
                         const SurfaceSource* surfaces) {
    Builder b(source, labels, store, options, surfaces);
    return b.run();
}

}  // namespace lightbox::octree
