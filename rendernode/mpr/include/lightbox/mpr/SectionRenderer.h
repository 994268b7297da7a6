/// @brief Samples MPR sections out of a brick store (level 0, trilinear, only the bricks a
/// section crosses) and draws them with window/level, labels and the linked-view overlays.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/mpr/SectionGeometry.h"

#include <cstdint>
#include <vector>

namespace lightbox::mpr {

/// A section's pixel grid: pixel (i, j)'s centre is origin + (i - (w-1)/2) s u + (j - (h-1)/2) s v,
/// so the tip lies at the image centre.
struct SectionGrid {
    int width = 256, height = 256;
    double pixelMm = 0.5;
    Vec3 pixelCentre(const SectionPlane& plane, int i, int j) const;
    /// Continuous pixel coordinates of in-plane coordinates (mm along u, v).
    std::array<double, 2> toPixel(const std::array<double, 2>& mm) const;
};

/// The values on one section: real units (slope * stored + intercept) of the level-0 trilinear
/// interpolation between voxel centres, NaN where a pixel centre lies outside the volume's
/// centres (any index coordinate outside [0, dims-1]); the nearest voxel's label (0 outside or
/// without labels).
struct SectionValues {
    SectionGrid grid;
    std::vector<float> value;
    std::vector<std::uint16_t> label;
    std::size_t bricksRead = 0;  ///< level-0 bricks decoded: those the section crosses
};

/// Reads a store's level 0 brick by brick: each pixel's 2x2x2 neighbourhood lies in the one brick
/// (apron included) whose interior holds its lower corner, so each brick is decoded once and
/// dropped before the next. Thread: one call at a time per sampler; the reader may be shared.
class SectionSampler {
public:
    explicit SectionSampler(const brick::BrickStoreReader& store) : store_(store) {}
    SectionValues sample(const SectionPlane& plane, const SectionGrid& grid) const;

private:
    const brick::BrickStoreReader& store_;
};

struct WindowLevel {
    double level = 40, window = 400;  ///< real units
};

/// How a section is drawn.
struct SectionStyle {
    WindowLevel window;
    float labelOpacity = 0.45f;  ///< label colours over the grey value
    double viewVectorMm = 20;    ///< drawn length of the view vector
};

/// An RGB8 image, rows top to bottom.
struct SectionImage {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb;
};

/// Grey by window/level (black outside the volume), label colours from the store's table blended
/// over it, then the overlays: the other two planes' intersection lines (each in its plane's
/// colour: axial red, coronal green, sagittal yellow), the frustum cut (cyan wedge edges, from the
/// near clip to the image border, its inside lightly tinted), the view vector (white, from the tip)
/// and the tip (a white ring).
SectionImage drawSection(const SectionValues& values, const SectionPlane& plane,
                         const std::array<SectionPlane, 3>& planes, const EndoscopeView& view,
                         const brick::StoreMetadata& store, const SectionStyle& style);

}  // namespace lightbox::mpr
