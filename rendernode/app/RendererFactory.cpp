/// @brief Which ImageRenderer a run gets: the GPU caster by default, the CPU reference on ask.
#include "app/GpuImageRenderer.h"
#include "app/ImageRenderer.h"
#include "app/ReferenceImageRenderer.h"

#include <stdexcept>

namespace lightbox::node {

std::unique_ptr<ImageRenderer> makeImageRenderer(RendererChoice choice, const RenderInputs& in) {
    switch (choice) {
        case RendererChoice::Default:
            return std::make_unique<GpuImageRenderer>(in, in.gpu);
        case RendererChoice::Reference: return std::make_unique<ReferenceImageRenderer>(in);
    }
    return nullptr;
}

}  // namespace lightbox::node
