/// @brief What lightbox-node renders with: one interface, a CPU reference and (later) a GPU
/// implementation, both returning raycast::RenderedImage per display image.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/display/DisplayModel.h"
#include "lightbox/display/Scene.h"
#include "lightbox/raycast/ReferenceRenderer.h"
#include "lightbox/raycast/TransferFunction.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string_view>
#include <vector>

namespace lightbox::node {

/// Everything a renderer is built from; the references outlive the renderer.
struct RenderInputs {
    const brick::BrickStoreReader& store;
    std::filesystem::path storePath;  ///< for error messages
    const display::DisplayModel& display;
    const display::Scene& scene;
    /// Resolved from the scene (inline points or preset); default-constructed for modes that
    /// use none (X-ray, MIP, iso, labels).
    raycast::TransferFunction transferFunction;
    int threads = 0;  ///< CPU worker threads; <= 0: all cores
    /// Where the scene's preset was (or would be) read from; empty when none was found.
    std::filesystem::path presetDir;
    /// GPU renderer settings (--gpu-budget, --full-quality).
    struct Gpu {
        std::uint64_t poolBudgetBytes = 1024ull << 20;
        bool fullQuality = false;
    } gpu;
};

class ImageRenderer {
public:
    virtual ~ImageRenderer() = default;
    /// "reference" or "gpu": the `renderer` of render-stats.json.
    virtual std::string_view kind() const = 0;
    /// How many images the caller should pass to one render() call; <= 0: the whole frame in
    /// one call (a GPU selects one working set for all of them). Per-image times in
    /// render-stats.json are the call's wall time divided by the images it rendered.
    virtual int batchSize() const { return 1; }
    /// Renders these images of the display (0 <= i < imageCount()), in order: one
    /// RenderedImage of imageWidth() x imageHeight() each, row 0 at the top.
    virtual std::vector<raycast::RenderedImage> render(const std::vector<int>& images) = 0;
    /// Renderer-specific figures (working-set bytes, upload times...), written as
    /// `renderer_stats` in render-stats.json; null for none.
    virtual nlohmann::json details() const { return nullptr; }
};

enum class RendererChoice {
    Default,    ///< the GPU renderer
    Reference,  ///< --reference
};

/// Builds the renderer; loading the volume (and any upload) happens here, so its cost is the
/// `setup_ms` of render-stats.json, not part of any image's time.
std::unique_ptr<ImageRenderer> makeImageRenderer(RendererChoice choice, const RenderInputs& in);

}  // namespace lightbox::node
