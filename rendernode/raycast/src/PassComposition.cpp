/// @brief Depth composition of two passes.
#include "lightbox/raycast/PassComposition.h"

#include <limits>
#include <stdexcept>

namespace lightbox::raycast {

std::vector<float> depthLimits(const RenderedImage& pass) {
    std::vector<float> out(pass.pixels.size());
    for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = pass.pixels[i].hit ? float(pass.pixels[i].depth) : -1.f;
    return out;
}

RenderedImage composeByDepth(const RenderedImage& a, const RenderedImage& b) {
    if (a.width != b.width || a.height != b.height || a.pixels.size() != b.pixels.size())
        throw std::invalid_argument("passes of different sizes do not compose");
    RenderedImage out;
    out.width = a.width;
    out.height = a.height;
    out.raysCast = a.raysCast + b.raysCast;
    out.pixels.resize(a.pixels.size());
    constexpr double kBehind = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < a.pixels.size(); ++i) {
        const RayResult& pa = a.pixels[i];
        const RayResult& pb = b.pixels[i];
        const bool aFront = (pa.hit ? pa.depth : kBehind) <= (pb.hit ? pb.depth : kBehind);
        const RayResult& f = aFront ? pa : pb;
        const RayResult& k = aFront ? pb : pa;
        RayResult& o = out.pixels[i];
        const double t = 1.0 - f.color.a;
        o.color = {f.color.r + t * k.color.r, f.color.g + t * k.color.g,
                   f.color.b + t * k.color.b, f.color.a + t * k.color.a};
        o.hit = pa.hit || pb.hit;
        o.depth = f.hit ? f.depth : (k.hit ? k.depth : -1.0);
        o.value = f.value;
    }
    return out;
}

}  // namespace lightbox::raycast
