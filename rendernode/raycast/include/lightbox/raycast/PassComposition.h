/// @brief Two render passes of one image composed by depth: per pixel the nearer result over
/// the farther, premultiplied, as a renderer's passes (a surface, then what lies in front
/// of it) combine.
#pragma once

#include "lightbox/raycast/ReferenceRenderer.h"

#include <vector>

namespace lightbox::raycast {

/// Where a pass ends each ray for the next one: the depth of its hits, -1 (no limit) where
/// it hit nothing.
std::vector<float> depthLimits(const RenderedImage& pass);

/// Per pixel: the two results ordered by depth (a pixel that hit nothing lies behind every
/// hit; equal depths keep `a` in front), the front one's premultiplied colour over the back
/// one's, colour = front + (1 - front alpha) * back; hit if either hit, depth the front hit's
/// (else -1), value the front's. Throws std::invalid_argument unless the sizes agree.
RenderedImage composeByDepth(const RenderedImage& a, const RenderedImage& b);

}  // namespace lightbox::raycast
