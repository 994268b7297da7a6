/// @brief From linear ray results to display pixels: window/level grey for MIP and X-ray,
/// premultiplied colour over black for DVR, iso and labels.
#pragma once

#include "lightbox/raycast/ReferenceRenderer.h"

#include <array>
#include <cstdint>
#include <optional>

namespace lightbox::raycast {

/// Linear values mapped to black..white: [lo, hi].
struct GreyWindow {
    double lo = 0, hi = 1;
};

/// The scene's window (center +- width/2) if it has one, else the range of the values of the
/// pixels the rays hit (an empty image maps [0, 1]).
GreyWindow greyWindow(const RenderedImage& image, const std::optional<display::WindowLevel>& w);
/// The same rule from the extremes of the hit values (lo > hi: none), for a window that spans
/// many images (a light-field frame).
GreyWindow greyWindowOfRange(double lo, double hi);

/// 8-bit RGBA of one pixel. MIP/X-ray: grey of value in the window, alpha 255 where hit.
/// DVR/iso/labels: the composited (premultiplied) colour clamped to [0, 1], alpha = opacity.
std::array<std::uint8_t, 4> toRgba8(const RayResult& r, display::RenderMode mode,
                                    const GreyWindow& w);

}  // namespace lightbox::raycast
