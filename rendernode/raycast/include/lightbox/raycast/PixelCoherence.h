/// @brief Pixel-space coherence (Neubauer et al. 2004, section 4.2.1): cast rays at the
/// corners of 8x8 tiles, fill a tile bilinearly where its corners agree, subdivide it where
/// they do not. A driver over any per-pixel cast function, so every mode can use it.
#pragma once

#include "lightbox/raycast/ReferenceRenderer.h"

#include <functional>

namespace lightbox::raycast {

/// The scene's knob: two cast pixels agree when both hit or both miss, every channel of the
/// colour (RGBA, premultiplied) lies within colorTolerance, the depth within depthToleranceMm
/// where they hit, and the value within valueTolerance (grey modes; infinite by default, so
/// colour decides). `enabled` is not read here: a null options pointer means off.
using CoherenceOptions = display::PixelCoherence;

/// Whether two ray results agree under the options.
bool coherent(const RayResult& a, const RayResult& b, const CoherenceOptions& o);

/// Casts a width x height image. Without options every pixel is cast, in the same call order
/// per pixel as a plain loop, so the result is bit-identical to cast(x, y) for each pixel.
/// With options: rays at the tile grid (every `tile` pixels, plus the last row and column);
/// a tile whose four corners agree (pairwise, `coherent`) gets every other pixel by bilinear
/// interpolation of the corners (colour, value, depth; hit as the corners'), otherwise it is
/// split in four at its middle pixel and each part handled the same way down to single
/// pixels. Its known failure: detail that lies wholly inside a tile and touches none of the
/// corners cast (a one-pixel line inside an 8x8 tile whose corners agree) is not seen at all.
/// The result does not depend on `threads` (tile rows are handled even rows first, then odd,
/// so no two threads touch a shared edge). `raysCast`, when given, receives the number of
/// calls of cast.
RenderedImage castImage(int width, int height, const std::function<RayResult(int, int)>& cast,
                        const CoherenceOptions* options, int threads, long* raysCast = nullptr);

}  // namespace lightbox::raycast
