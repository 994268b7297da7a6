/// @brief Which ImageRenderer a run gets. The GPU renderer (rendernode/gl) becomes the
/// default here once it lands; until then the default is the CPU reference.
#include "app/ImageRenderer.h"
#include "app/ReferenceImageRenderer.h"

namespace lightbox::node {

std::unique_ptr<ImageRenderer> makeImageRenderer(RendererChoice choice, const RenderInputs& in) {
    switch (choice) {
        case RendererChoice::Default:
        case RendererChoice::Reference:
            return std::make_unique<ReferenceImageRenderer>(in);
    }
    return nullptr;
}

}  // namespace lightbox::node
