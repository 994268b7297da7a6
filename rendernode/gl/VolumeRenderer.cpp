/// @brief The GPU frame: select, stream and upload bricks, index them, cast, read back.
#include "gl/VolumeRenderer.h"

#include "gl/GlError.h"
#include "lightbox/raycast/RayFrame.h"
#include "lightbox/raycast/TransferFunction.h"
#include "shaders/BrickPoolLayout.h"
#include "shaders/RaycastLayout.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace lightbox::gl {

using brick::Channel;
using namespace layout;

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

vec4 v4(display::Vec3 v, double w = 0) { return {float(v.x), float(v.y), float(v.z), float(w)}; }

template <typename T>
std::span<const std::byte> bytesOf(const std::vector<T>& v) {
    return std::as_bytes(std::span<const T>(v));
}

// Grows a buffer to at least `bytes` (immutable storage: a new one when too small).
void ensureBuffer(Buffer& b, std::size_t bytes) {
    bytes = std::max<std::size_t>(bytes, 16);
    if (b.size() < bytes) b = Buffer(bytes);
}

int max3DTextureSize() {
    GLint n = 0;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &n);
    return n;
}

}  // namespace

VolumeRenderer::VolumeRenderer(const HeadlessEglPlatform& platform,
                               const brick::BrickStoreReader& store,
                               VolumeRendererOptions options)
    : store_(store),
      options_(std::move(options)),
      // The platform's context must be current on this thread.
      tuning_(casterTuning(platform.capabilities(), options_.tileEdge, options_.simdLanes)) {
    program(LB_MODE_DVR, LB_RAYS_AFFINE, 0);  // compile errors surface here, not mid-frame
}

const ComputeProgram& VolumeRenderer::program(int mode, int rays, int flags) {
    const auto key = std::make_tuple(mode, rays, flags);
    auto it = programs_.find(key);
    if (it == programs_.end()) {
        std::vector<std::string> defines{"LB_MODE " + std::to_string(mode),
                                         "LB_RAYS " + std::to_string(rays),
                                         "LB_FLAGS " + std::to_string(flags)};
        for (auto& d : tuning_.defines()) defines.push_back(std::move(d));
        it = programs_.emplace(key, ComputeProgram(library_, "raycast.comp", defines)).first;
    }
    return it->second;
}

VolumeRenderer::~VolumeRenderer() {
    streamer_.reset();
    if (indexTexture_) glDeleteTextures(1, &indexTexture_);
    if (tfTableTexture_) glDeleteTextures(1, &tfTableTexture_);
}

int VolumeRenderer::budgetSlots(const loader::ChannelNeeds& needs) const {
    const auto g = slotGridForBudget(store_.metadata(), needs.gradient, needs.label,
                                     options_.poolBudgetBytes, max3DTextureSize());
    return g[0] * g[1] * g[2];
}

void VolumeRenderer::ensurePool(const loader::ChannelNeeds& needs, int minSlots, int slots) {
    const bool sameChannels = pool_ && poolChannels_.gradient == needs.gradient &&
                              poolChannels_.label == needs.label &&
                              poolChannels_.scalar == needs.scalar;
    if (sameChannels && pool_->capacity() >= minSlots) return;
    const auto& meta = store_.metadata();
    BrickPoolOptions po;
    po.gradient = needs.gradient;
    po.labels = needs.label;
    const std::uint64_t perSlot = budgetBytesPerSlot(meta, po.gradient, po.labels);
    const std::uint64_t want = std::uint64_t(slots) * perSlot + sizeof(layout::PoolHeader);
    po.slotGrid = slotGridForBudget(meta, po.gradient, po.labels,
                                    std::min(want, options_.poolBudgetBytes), max3DTextureSize());
    pool_.reset();  // free the old atlases before allocating the new ones
    pool_ = std::make_unique<BrickPool>(meta, po);
    residency_ = std::make_unique<loader::ResidencyTable>(pool_->capacity());
    slotCellRanges_.assign(std::size_t(pool_->capacity()), {});
    slotLabelMasks_.assign(std::size_t(pool_->capacity()), {});
    slotsWithoutCellBox_.clear();
    cellBoxKey_.reset();
    // Pin the coarse levels into at most an eighth of the pool: always a stand-in to sample.
    for (std::uint32_t n : loader::pinnedNodes(store_, std::max(1, pool_->capacity() / 8)))
        residency_->pin(n);
    if (streamer_) streamer_->setChannels(needs);
    else
        streamer_ = std::make_unique<loader::BrickStreamer>(
            store_, needs, loader::BrickStreamerOptions{std::max(1, options_.decodeThreads), 64});
    poolChannels_ = needs;
}

void VolumeRenderer::loadWorkingSet(const loader::WorkingSet& ws) {
    const std::vector<std::uint32_t> missing = residency_->beginFrame(ws);
    stats_.uploadedBricks = 0;
    stats_.converged = true;
    if (missing.empty()) return;
    streamer_->request(missing);
    // Missing pinned nodes come first: the coarse stand-ins are always waited for, the rest
    // only within the frame's load budget (later frames pick up what keeps decoding).
    std::size_t mustHave = 0;
    while (mustHave < missing.size() && residency_->isPinned(missing[mustHave])) ++mustHave;
    const auto start = Clock::now();
    const double budget = options_.frameLoadBudgetMs;
    std::size_t settled = 0;
    for (bool first = true; settled < missing.size(); first = false) {
        // Take what is decoded already; then wait for more while the budget allows.
        if (!first) {
            const double spent = msSince(start);
            if (settled >= mustHave && budget >= 0 && spent >= budget) break;
            const double wait = settled >= mustHave && budget >= 0 ? budget - spent : 200.0;
            if (!streamer_->wait(std::chrono::milliseconds(
                    std::max(1, int(std::min(wait, 200.0))))) &&
                streamer_->queued() == 0)
                break;
        }
        for (auto& b : streamer_->take(32)) {
            ++settled;
            if (!b.error.empty()) {
                if (options_.corruptBrickIsError) throw brick::StoreError(b.error);
                // Never render a brick that failed its checksum: its ancestor stands in.
                spdlog::warn("lightbox-node: {}", b.error);
                continue;
            }
            const auto a = residency_->assign(b.node);
            if (!a) continue;  // every slot holds a wanted or pinned brick: ancestor stands in
            for (Channel c : {Channel::Scalar, Channel::Gradient, Channel::Label}) {
                const auto& bytes = b.channels[std::size_t(c)];
                if (!bytes.empty()) pool_->uploadChannel(a->slot, c, bytes);
            }
            pool_->setBrickInfo(a->slot, store_.nodes()[b.node], b.node);
            slotCellRanges_[std::size_t(a->slot)] = std::move(b.cellRanges);
            slotLabelMasks_[std::size_t(a->slot)] = std::move(b.cellLabelMasks);
            slotsWithoutCellBox_.push_back(a->slot);
            if (slotsWithoutCellBox_.size() > slotCellRanges_.size()) {  // frames of other modes
                slotsWithoutCellBox_.clear();
                cellBoxKey_.reset();  // the next DVR, iso or labels frame redoes every slot
            }
            ++stats_.uploadedBricks;
        }
    }
    stats_.converged = settled >= missing.size();
}

void VolumeRenderer::uploadIndex(const loader::OctreeIndex& index) {
    const auto& entries = index.entries();
    const std::size_t bytes = entries.size() * sizeof(loader::IndexEntry);
    if (indexBuffer_.size() < bytes) {
        indexBuffer_ = Buffer(std::max<std::size_t>(bytes, 4096) * 2);
        if (!indexTexture_) glCreateTextures(GL_TEXTURE_BUFFER, 1, &indexTexture_);
        glTextureBuffer(indexTexture_, GL_RGBA32I, indexBuffer_.id());
        checkGlError("creating the octree index texture");
    }
    indexBuffer_.write(0, bytesOf(entries));
}

void VolumeRenderer::updateCellBoxes(const CellBoxKey& key) {
    const auto hasCells = [&](int s) {
        return key.labels ? !slotLabelMasks_[std::size_t(s)].empty()
                          : !slotCellRanges_[std::size_t(s)].empty();
    };
    std::vector<int> slots;
    if (cellBoxKey_ == key) {
        slots.swap(slotsWithoutCellBox_);
    } else {  // a new transfer function, iso value or label set: every slot's box changes
        for (int s = 0; s < pool_->capacity(); ++s)
            if (hasCells(s)) slots.push_back(s);
        cellBoxKey_ = key;
        slotsWithoutCellBox_.clear();
    }
    for (int s : slots) {
        // Without cell data the slot keeps the box of every cell its upload gave it.
        if (!hasCells(s)) continue;
        const auto& layout = pool_->cellLayout();
        pool_->setVisibleCellBoxes(
            s, key.labels ? loader::visibleOctantLabelCellBoxes(slotLabelMasks_[std::size_t(s)],
                                                                layout, key.labelBits)
                          : loader::visibleOctantCellBoxes(slotCellRanges_[std::size_t(s)], layout,
                                                           key.range));
    }
    pool_->flushCellBoxes();
}

VolumeRenderer::FramePlan VolumeRenderer::selectFrame(const display::DisplayModel& d,
                                                      const display::Scene& scene,
                                                      const std::vector<int>& images) {
    const auto t = Clock::now();
    const auto& meta = store_.metadata();
    raycast::TransferFunction tf =
        raycast::resolveTransferFunction(scene.transferFunction, options_.presetDir);
    FramePlan plan;
    plan.setup = raycast::makeRenderSetup(scene, meta.geometry, tf, &d, &meta.labels);
    if (plan.setup.clipPlanes.size() > std::size_t(LB_MAX_CLIP_PLANES))
        throw std::invalid_argument("at most " + std::to_string(LB_MAX_CLIP_PLANES) +
                                    " clip planes, display depth clip included");
    if (plan.setup.mode == display::RenderMode::Endoscopy && !plan.setup.background.empty())
        throw std::invalid_argument(
            "the GPU caster draws no endoscopy background objects yet: render with --reference");
    plan.needs = loader::channelsForScene(scene, meta);
    const int maxSlots = budgetSlots(plan.needs);

    display::Scene selectionScene = scene;
    if (options_.fullQuality) selectionScene.quality.lodBias = -64;
    loader::SelectionRequest req;
    req.display = &d;
    req.scene = &selectionScene;
    req.transferFunction = tf;
    req.tiles = images;
    req.channels = plan.needs;
    req.budgetBytes = std::uint64_t(maxSlots) * loader::decodedBytesPerNode(meta, plan.needs);
    plan.workingSet = loader::selectWorkingSet(store_, req);
    // The modes whose rays skip the cells with nothing to show (MIP and X-ray take them all).
    plan.skipCells = options_.skipEmptyCells && (scene.mode == display::RenderMode::Dvr ||
                                                 scene.mode == display::RenderMode::Iso ||
                                                 scene.mode == display::RenderMode::Endoscopy ||
                                                 scene.mode == display::RenderMode::Labels);
    stats_.selectMs = msSince(t);
    return plan;
}

void VolumeRenderer::streamFrame(const FramePlan& plan) {
    auto t = Clock::now();
    const loader::WorkingSet& ws = plan.workingSet;
    const int maxSlots = budgetSlots(plan.needs);
    // Headroom for the pinned coarse levels and for the next frames' refinements.
    const int wanted = int(ws.resident.size());
    ensurePool(plan.needs, std::min(maxSlots, wanted + 1),
               std::min(maxSlots, std::max(64, wanted + wanted / 4 + 16)));
    stats_.poolMs = msSince(t);
    if (plan.skipCells && !cellRangesOn_) {
        // Bricks decoded for earlier frames of other modes have no ranges: load them again.
        cellRangesOn_ = true;
        streamer_->setCellRanges(true);
        for (int s = 0; s < pool_->capacity(); ++s)
            if (const auto node = residency_->nodeIn(s);
                node && slotCellRanges_[std::size_t(s)].empty() &&
                slotLabelMasks_[std::size_t(s)].empty())
                residency_->release(*node);
    }
    stats_.residentNodes = int(ws.resident.size());
    stats_.leaves = int(ws.leaves.size());
    stats_.residentBytes = ws.totalResident();
    stats_.fullResolutionBytes = ws.totalFullResolution();
    stats_.budgetLimited = ws.budgetLimited;
    stats_.poolSlots = pool_->capacity();
    stats_.poolGpuBytes = pool_->gpuBytes();

    t = Clock::now();
    loadWorkingSet(ws);
    stats_.loadMs = msSince(t);
}

void VolumeRenderer::buildIndex(const loader::WorkingSet& ws) {
    const auto t = Clock::now();
    const loader::OctreeIndex index =
        loader::OctreeIndex::build(store_, ws, [&](const loader::SelectionLeaf& leaf) {
            if (leaf.state == loader::LeafState::Transparent ||
                leaf.state == loader::LeafState::Culled)
                return -1;
            const auto anc = residency_->residentAncestor(store_, leaf.node);
            if (!anc) return -1;
            return residency_->slotOf(*anc).value_or(-1);
        });
    uploadIndex(index);
    stats_.indexEntries = int(index.entries().size());
    stats_.indexMs = msSince(t);
}

const raycast::TransferTable& VolumeRenderer::transferTable(const raycast::RenderSetup& setup) {
    static const raycast::TransferTable kNone;
    if (setup.mode != display::RenderMode::Dvr) return kNone;
    const int rows = store_.layout().levelCount() + 1;
    // Rebuilt only when the function or the step changes (up to 16384 texels per row:
    // milliseconds of pow).
    std::vector<double> key{setup.stepMm, setup.voxelMm, double(rows)};
    for (const auto& q : setup.transferFunction.points())
        key.insert(key.end(), {q.value, q.rgba[0], q.rgba[1], q.rgba[2], q.rgba[3]});
    if (key != tfTableKey_) {
        tfTableKey_ = key;
        tfTable_ = raycast::buildTransferTable(setup.transferFunction, rows - 1, setup.stepMm,
                                               setup.voxelMm);
        if (!tfTable_.empty()) {
            const std::size_t bytes = tfTable_.rgba.size() * sizeof(float);
            if (tfTableBuffer_.size() < bytes) {
                tfTableBuffer_ = Buffer(bytes);
                if (!tfTableTexture_) glCreateTextures(GL_TEXTURE_BUFFER, 1, &tfTableTexture_);
                glTextureBuffer(tfTableTexture_, GL_RGBA32F, tfTableBuffer_.id());
            }
            tfTableBuffer_.write(0, std::as_bytes(std::span(tfTable_.rgba)));
            checkGlError("uploading the transfer-function table");
        }
    }
    stats_.tfTableTexels = tfTable_.texels;
    return tfTable_;
}

void VolumeRenderer::updateCellBoxes(const FramePlan& plan) {
    const auto& setup = plan.setup;
    const auto& meta = store_.metadata();
    CellBoxKey key;
    if (setup.mode == display::RenderMode::Labels) {
        // The shader's test: id != 0, id < the table's size, alpha > 0 (hidden ids have 0).
        key.labels = true;
        for (std::size_t id = 1; id < setup.labels.size(); ++id)
            if (setup.labels[id].visible && setup.labels[id].rgba[3] > 0)
                key.labelBits |= loader::labelBit(std::uint32_t(id));
    } else if (setup.mode == display::RenderMode::Iso ||
               setup.mode == display::RenderMode::Endoscopy) {
        key.range = {setup.mode == display::RenderMode::Iso ? setup.iso.value
                                                            : setup.foreground.threshold, std::numeric_limits<double>::infinity(),
                     meta.rescaleSlope, meta.rescaleIntercept};
    } else {
        // What the working-set selector culls whole leaves by, here per cell.
        double lo = 0, hi = 0;
        setup.transferFunction.opaqueRange(lo, hi);
        key.range = {lo, hi, meta.rescaleSlope, meta.rescaleIntercept};
    }
    const auto t = Clock::now();
    updateCellBoxes(key);
    stats_.indexMs += msSince(t);
}

void VolumeRenderer::uploadStyles(const raycast::RenderSetup& setup) {
    std::vector<TfPointGpu> tfPoints;
    for (const auto& pt : setup.transferFunction.points())
        tfPoints.push_back({{float(pt.rgba[0]), float(pt.rgba[1]), float(pt.rgba[2]),
                             float(pt.rgba[3])},
                            {float(pt.value), 0, 0, 0}});
    if (tfPoints.empty()) tfPoints.push_back({});
    std::vector<vec4> labelStyles;
    for (const auto& l : setup.labels)
        labelStyles.push_back({float(l.rgba[0]), float(l.rgba[1]), float(l.rgba[2]),
                               l.visible ? float(l.rgba[3]) : 0.f});
    if (labelStyles.empty()) labelStyles.push_back({0, 0, 0, 0});
    ensureBuffer(tfBuffer_, tfPoints.size() * sizeof(TfPointGpu));
    tfBuffer_.write(0, bytesOf(tfPoints));
    ensureBuffer(labelBuffer_, labelStyles.size() * sizeof(vec4));
    labelBuffer_.write(0, bytesOf(labelStyles));
}

void VolumeRenderer::dispatch(const RaycastParams& params, const std::vector<RayFrameGpu>& frames,
                              int mode, int rays, int flags) {
    const int W = params.imageWidth, H = params.imageHeight, m = params.imageCount;
    ensureBuffer(params_, sizeof(RaycastParams));
    params_.write(0, std::as_bytes(std::span<const RaycastParams>(&params, 1)));
    ensureBuffer(frames_, frames.size() * sizeof(RayFrameGpu));
    frames_.write(0, bytesOf(frames));
    ensureBuffer(results_, std::size_t(W) * H * std::size_t(m) * sizeof(RayResultGpu));

    const auto t = Clock::now();
    const ComputeProgram& caster = program(mode, rays, flags);
    caster.use();
    pool_->bind();
    glBindTextureUnit(LB_OCTREE_INDEX_UNIT, indexTexture_);
    if (flags & LB_FLAG_TF_TABLE) glBindTextureUnit(LB_TF_TABLE_UNIT, tfTableTexture_);
    params_.bindBase(GL_UNIFORM_BUFFER, LB_RAYCAST_PARAMS_BINDING);
    frames_.bindBase(GL_SHADER_STORAGE_BUFFER, LB_RAY_FRAMES_BINDING);
    tfBuffer_.bindBase(GL_SHADER_STORAGE_BUFFER, LB_TRANSFER_FUNCTION_BINDING);
    labelBuffer_.bindBase(GL_SHADER_STORAGE_BUFFER, LB_LABEL_STYLES_BINDING);
    results_.bindBase(GL_SHADER_STORAGE_BUFFER, LB_RAY_RESULTS_BINDING);
    caster.dispatchCovering({W, H, m});
    glFinish();
    checkGlError("casting rays");
    stats_.renderMs += msSince(t);
}

void VolumeRenderer::readBack(const RaycastParams& params, int count,
                              std::vector<raycast::RenderedImage>& out) {
    const auto t = Clock::now();
    const int W = params.imageWidth, H = params.imageHeight;
    readback_.resize(std::size_t(W) * H * std::size_t(count));
    results_.read(0, std::as_writable_bytes(std::span<RayResultGpu>(readback_)));
    for (int i = 0; i < count; ++i) {
        raycast::RenderedImage img;
        img.width = W;
        img.height = H;
        img.pixels.resize(std::size_t(W) * H);
        const RayResultGpu* src = readback_.data() + std::size_t(i) * W * H;
        for (std::size_t k = 0; k < img.pixels.size(); ++k) {
            auto& px = img.pixels[k];
            px.color = {src[k].color.x, src[k].color.y, src[k].color.z, src[k].color.w};
            px.value = src[k].valueDepthHit.x;
            px.depth = src[k].valueDepthHit.y;
            px.hit = src[k].valueDepthHit.z > 0.5f;
            stats_.samples += std::uint64_t(src[k].valueDepthHit.w);
        }
        out.push_back(std::move(img));
    }
    stats_.readbackMs += msSince(t);
}

std::vector<raycast::RenderedImage> VolumeRenderer::render(const display::DisplayModel& d,
                                                           const display::Scene& scene,
                                                           std::vector<int> images,
                                                           const std::function<bool()>& stopEarly) {
    return renderImages(d, scene, std::move(images), stopEarly, nullptr);
}

std::vector<raycast::RenderedImage> VolumeRenderer::renderPass(
    const display::DisplayModel& d, const display::Scene& scene, std::vector<int> images,
    const std::vector<std::vector<float>>& depthLimits) {
    if (images.empty())
        for (int i = 0; i < d.imageCount(); ++i) images.push_back(i);
    const std::size_t pixels = std::size_t(d.imageWidth()) * std::size_t(d.imageHeight());
    if (depthLimits.size() != images.size())
        throw std::invalid_argument("a pass needs one depth image per image: " +
                                    std::to_string(depthLimits.size()) + " for " +
                                    std::to_string(images.size()));
    for (const auto& l : depthLimits)
        if (l.size() != pixels)
            throw std::invalid_argument("a pass's depth image has " + std::to_string(l.size()) +
                                        " pixels, not the display's " + std::to_string(pixels));
    return renderImages(d, scene, std::move(images), {}, &depthLimits);
}

std::vector<raycast::RenderedImage> VolumeRenderer::renderImages(
    const display::DisplayModel& d, const display::Scene& scene, std::vector<int> images,
    const std::function<bool()>& stopEarly, const std::vector<std::vector<float>>* depthLimits) {
    stats_ = {};
    const auto& meta = store_.metadata();
    if (images.empty())
        for (int i = 0; i < d.imageCount(); ++i) images.push_back(i);
    for (int i : images)
        if (i < 0 || i >= d.imageCount())
            throw std::invalid_argument("image " + std::to_string(i) + " is not one of the " +
                                        std::to_string(d.imageCount()) + " of display '" +
                                        d.name + "'");
    const display::Camera* camera = scene.camera ? &*scene.camera : nullptr;

    const FramePlan plan = selectFrame(d, scene, images);
    streamFrame(plan);
    buildIndex(plan.workingSet);
    const raycast::TransferTable& table = transferTable(plan.setup);
    if (plan.skipCells) updateCellBoxes(plan);
    uploadStyles(plan.setup);

    const auto& dims = meta.geometry.dims;
    RaycastParams p = raycast::packRaycastParams(
        plan.setup, {int(dims[0]), int(dims[1]), int(dims[2])}, int(meta.brickSize), d, table,
        tuning_.tileEdge, camera);
    const int flags = raycast::casterFlags(
                          plan.setup,
                          {plan.needs.gradient, loader::shadingUsesGradients(plan.setup.shading),
                           plan.skipCells},
                          table) |
                      (depthLimits ? LB_FLAG_DEPTH_LIMIT : 0);
    const bool lenticular = d.kind == display::DisplayKind::Lenticular;
    const bool endoscope = d.kind == display::DisplayKind::Endoscope;
    const int rays = lenticular ? LB_RAYS_LENTICULAR : endoscope ? LB_RAYS_ENDOSCOPE : LB_RAYS_AFFINE;

    const std::size_t perImage = std::size_t(p.imageWidth) * p.imageHeight * sizeof(RayResultGpu);
    // An interruptible render dispatches a few images at a time (enough to fill the device)
    // so that a newer scene waits for at most one small dispatch.
    const int batch = int(std::clamp<std::size_t>(options_.resultBudgetBytes / perImage, 1,
                                                  stopEarly ? 4 : 64));
    std::vector<raycast::RenderedImage> out;
    out.reserve(images.size());
    for (std::size_t first = 0; first < images.size(); first += std::size_t(batch)) {
        if (first > 0 && stopEarly && stopEarly()) break;
        const int m = int(std::min<std::size_t>(std::size_t(batch), images.size() - first));
        std::vector<RayFrameGpu> frames(static_cast<std::size_t>(m));
        if (!lenticular && !endoscope)
            for (int i = 0; i < m; ++i) {
                const raycast::RayFrame f = raycast::rayFrame(d, camera, images[first + i]);
                const double tMin = std::isinf(f.tMin) ? -1e30 : f.tMin;
                frames[std::size_t(i)] = {v4(f.o0, tMin), v4(f.ox), v4(f.oy),
                                          v4(f.d0), v4(f.dx), v4(f.dy)};
            }
        p.imageCount = m;
        if (depthLimits) {
            std::vector<float> limits;
            limits.reserve(perImage / sizeof(RayResultGpu) * std::size_t(m));
            for (int i = 0; i < m; ++i) {
                const auto& l = (*depthLimits)[first + std::size_t(i)];
                limits.insert(limits.end(), l.begin(), l.end());
            }
            ensureBuffer(depthIn_, limits.size() * sizeof(float));
            depthIn_.write(0, bytesOf(limits));
            depthIn_.bindBase(GL_SHADER_STORAGE_BUFFER, LB_DEPTH_IN_BINDING);
        }
        dispatch(p, frames, int(scene.mode), rays, flags);
        readBack(p, m, out);
    }
    return out;
}

}  // namespace lightbox::gl
