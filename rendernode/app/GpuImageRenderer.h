/// @brief ImageRenderer over the GPU caster (rendernode/gl): headless EGL, adaptive working
/// set, stackless octree walk. The default renderer of lightbox-node.
#pragma once

#include "app/ImageRenderer.h"

#include <map>
#include <memory>

namespace lightbox::gl {
class HeadlessEglPlatform;
class VolumeRenderer;
}  // namespace lightbox::gl

namespace lightbox::node {

using GpuOptions = RenderInputs::Gpu;

class GpuImageRenderer : public ImageRenderer {
public:
    /// Creates the EGL context (throws gl::GlError with one line when none can be had).
    GpuImageRenderer(const RenderInputs& in, const GpuOptions& options);
    ~GpuImageRenderer() override;

    std::string_view kind() const override { return "gpu"; }
    /// One working set serves many images; 16 projector tiles keep the readback bounded.
    int batchSize() const override { return 16; }
    std::vector<raycast::RenderedImage> render(const std::vector<int>& images) override;
    /// The working set and timings of every call, and the GL context's capabilities.
    nlohmann::json details() const override;

private:
    const display::DisplayModel& display_;
    const display::Scene& scene_;
    std::unique_ptr<gl::HeadlessEglPlatform> platform_;
    std::unique_ptr<gl::VolumeRenderer> renderer_;
    nlohmann::json calls_ = nlohmann::json::array();
    /// Volume samples of the latest render of each batch (the shader counts them): a frame's.
    std::map<std::vector<int>, std::uint64_t> samplesPerBatch_;
    std::uint64_t frameSamples() const;
};

}  // namespace lightbox::node
