/// @brief The CPU reference behind `lightbox-node render --reference`.
#include "app/ReferenceImageRenderer.h"

#include "lightbox/brick/BrickFormat.h"

#include <string>

namespace lightbox::node {

namespace {

using display::RenderMode;

raycast::DenseVolume loadVolume(const RenderInputs& in) {
    const RenderMode mode = in.scene.mode;
    const bool labels = mode == RenderMode::Labels;
    const bool gradients =
        mode == RenderMode::Dvr || mode == RenderMode::Iso || mode == RenderMode::Endoscopy;
    // Background objects' distance fields, the visible ones only (a full grid each).
    std::vector<std::uint32_t> surfaces;
    if (mode == RenderMode::Endoscopy)
        for (const auto& o : in.scene.background)
            if (o.visible) surfaces.push_back(o.label);
    try {
        return raycast::loadLevel0(in.store, labels, gradients, surfaces);
    } catch (const brick::StoreError& e) {
        // Blob errors name the node, not the file.
        throw brick::StoreError(in.storePath.string() + ": " + e.what());
    }
}

}  // namespace

ReferenceImageRenderer::ReferenceImageRenderer(const RenderInputs& in)
    : display_(in.display),
      scene_(in.scene),
      threads_(in.threads),
      volume_(loadVolume(in)),
      setup_(raycast::makeRenderSetup(in.scene, volume_.geometry, in.transferFunction, &in.display,
                                      &in.store.metadata().labels)) {
    // Every background object has its field (loadLevel0 threw otherwise); checked here too.
    if (in.scene.mode == RenderMode::Endoscopy) raycast::requireBackgroundFields(setup_, volume_);
}

std::vector<raycast::RenderedImage> ReferenceImageRenderer::render(const std::vector<int>& images) {
    std::vector<raycast::RenderedImage> out;
    out.reserve(images.size());
    const display::Camera* camera = scene_.camera ? &*scene_.camera : nullptr;
    const auto& coherence = scene_.quality.pixelCoherence;
    for (int i : images) {
        out.push_back(raycast::renderImage(setup_, volume_, display_, camera, i, threads_,
                                           coherence.enabled ? &coherence : nullptr));
        raysCast_ += out.back().raysCast;
        pixels_ += long(out.back().pixels.size());
    }
    return out;
}

nlohmann::json ReferenceImageRenderer::details() const {
    return {{"pixel_coherence", scene_.quality.pixelCoherence.enabled},
            {"rays_cast", raysCast_},
            {"pixels", pixels_},
            {"fraction_cast", pixels_ > 0 ? double(raysCast_) / double(pixels_) : 0.0}};
}

}  // namespace lightbox::node
