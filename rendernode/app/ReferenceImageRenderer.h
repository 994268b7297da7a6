/// @brief ImageRenderer over the CPU reference ray caster: the whole level 0 in memory, double
/// precision, no LOD. Golden images for tests and benchmarks.
#pragma once

#include "app/ImageRenderer.h"
#include "lightbox/raycast/DenseVolume.h"

namespace lightbox::node {

class ReferenceImageRenderer : public ImageRenderer {
public:
    /// Decodes level 0 of the store (labels only for the labels mode, stored gradients only for
    /// the shaded modes). Throws brick::StoreError (prefixed with the store's path) on a
    /// corrupt blob.
    explicit ReferenceImageRenderer(const RenderInputs& in);

    std::string_view kind() const override { return "reference"; }
    std::vector<raycast::RenderedImage> render(const std::vector<int>& images) override;
    /// {"pixel_coherence": bool, "rays_cast", "pixels", "fraction_cast"} over the images so far.
    nlohmann::json details() const override;

private:
    const display::DisplayModel& display_;
    const display::Scene& scene_;
    int threads_;
    raycast::DenseVolume volume_;
    raycast::RenderSetup setup_;
    long raysCast_ = 0, pixels_ = 0;
};

}  // namespace lightbox::node
