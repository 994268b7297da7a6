/// @brief Window/level and colour quantisation of reference images.
#include "lightbox/raycast/ImageMapping.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lightbox::raycast {

namespace {

std::uint8_t unorm8(double x) {
    if (!(x > 0)) return 0;  // NaN too
    if (x >= 1) return 255;
    return static_cast<std::uint8_t>(std::lround(x * 255.0));
}

}  // namespace

GreyWindow greyWindow(const RenderedImage& image, const std::optional<display::WindowLevel>& w) {
    if (w) return {w->center - 0.5 * w->width, w->center + 0.5 * w->width};
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const RayResult& r : image.pixels) {
        if (!r.hit || !std::isfinite(r.value)) continue;
        lo = std::min(lo, r.value);
        hi = std::max(hi, r.value);
    }
    return greyWindowOfRange(lo, hi);
}

GreyWindow greyWindowOfRange(double lo, double hi) {
    if (!(lo < hi)) return lo == hi ? GreyWindow{lo - 0.5, lo + 0.5} : GreyWindow{0, 1};
    return {lo, hi};
}

std::array<std::uint8_t, 4> toRgba8(const RayResult& r, display::RenderMode mode,
                                    const GreyWindow& w) {
    if (mode == display::RenderMode::Mip || mode == display::RenderMode::Xray) {
        if (!r.hit) return {0, 0, 0, 0};
        const std::uint8_t g = unorm8((r.value - w.lo) / (w.hi - w.lo));
        return {g, g, g, 255};
    }
    // An endoscope image is opaque: black where nothing is hit or no ray leaves the lens.
    if (mode == display::RenderMode::Endoscopy)
        return {unorm8(r.color.r), unorm8(r.color.g), unorm8(r.color.b), 255};
    return {unorm8(r.color.r), unorm8(r.color.g), unorm8(r.color.b), unorm8(r.color.a)};
}

}  // namespace lightbox::raycast
