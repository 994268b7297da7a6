/// @brief The GPU renderer behind lightbox-node render, and what it reports per call.
#include "app/GpuImageRenderer.h"

#include "gl/HeadlessEglPlatform.h"
#include "gl/VolumeRenderer.h"

#include <thread>

namespace lightbox::node {

GpuImageRenderer::GpuImageRenderer(const RenderInputs& in, const GpuOptions& options)
    : display_(in.display), scene_(in.scene) {
    platform_ = std::make_unique<gl::HeadlessEglPlatform>();
    gl::VolumeRendererOptions o;
    o.poolBudgetBytes = options.poolBudgetBytes;
    o.fullQuality = options.fullQuality;
    o.presetDir = in.presetDir;
    const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
    o.decodeThreads = in.threads > 0 ? in.threads : cores;
    renderer_ = std::make_unique<gl::VolumeRenderer>(*platform_, in.store, o);
}

GpuImageRenderer::~GpuImageRenderer() = default;

std::vector<raycast::RenderedImage> GpuImageRenderer::render(const std::vector<int>& images) {
    auto out = renderer_->render(display_, scene_, images);
    const gl::RenderStats& s = renderer_->stats();
    samplesPerBatch_[images] = s.samples;
    calls_.push_back({{"images", images.size()},
                      {"samples", s.samples},
                      {"select_ms", s.selectMs},
                      {"pool_ms", s.poolMs},
                      {"load_ms", s.loadMs},
                      {"index_ms", s.indexMs},
                      {"gpu_ms", s.renderMs},
                      {"readback_ms", s.readbackMs},
                      {"uploaded_bricks", s.uploadedBricks},
                      {"resident_nodes", s.residentNodes},
                      {"leaves", s.leaves},
                      {"index_entries", s.indexEntries},
                      {"resident_bytes", s.residentBytes},
                      {"full_resolution_bytes", s.fullResolutionBytes},
                      {"budget_limited", s.budgetLimited},
                      {"pool_slots", s.poolSlots},
                      {"pool_gpu_bytes", s.poolGpuBytes},
                      {"tf_table_texels", s.tfTableTexels}});
    return out;
}

std::uint64_t GpuImageRenderer::frameSamples() const {
    std::uint64_t n = 0;
    for (const auto& [images, samples] : samplesPerBatch_) n += samples;
    return n;
}

nlohmann::json GpuImageRenderer::details() const {
    return {{"gl", gl::toJson(platform_->capabilities())},
            {"tile_edge", renderer_->tileEdge()},
            {"samples", frameSamples()},
            {"calls", calls_}};
}

}  // namespace lightbox::node
