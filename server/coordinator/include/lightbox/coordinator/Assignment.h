/// @brief How a display's images are split over nodes: contiguous ranges (neighbouring projectors
/// share bricks), sized in proportion to each node's speed, and the frame time a split predicts.
#pragma once

#include <vector>

namespace lightbox::coordinator {

/// Image counts for nodes of the given weights (speeds, > 0; equal weights: equal counts).
/// Largest-remainder rounding of images * w_i / sum(w); the counts sum to `images`, and while
/// images >= nodes every node gets at least one, so that a slow node keeps being measured.
std::vector<int> splitProportional(int images, const std::vector<double>& weights);

/// Cuts `images` (in order) into consecutive runs of the given counts.
std::vector<std::vector<int>> contiguousRanges(const std::vector<int>& images,
                                               const std::vector<int>& counts);

/// The frame time a split predicts: the slowest node's count x its per-tile ms.
double predictedFrameMs(const std::vector<int>& counts, const std::vector<double>& tileMs);

}  // namespace lightbox::coordinator
