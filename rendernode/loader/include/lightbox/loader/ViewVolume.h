/// @brief The world region the assigned tiles of a display can see, as convex frusta, and
/// conservative box tests against them and the scene's clip planes.
#pragma once

#include "lightbox/display/DisplayModel.h"
#include "lightbox/display/Scene.h"

#include <array>
#include <limits>
#include <vector>

namespace lightbox::loader {

using display::Vec3;

/// Keeps points with dot(normal, p) + offset >= 0.
struct HalfSpace {
    Vec3 normal;
    double offset = 0;
    double eval(const Vec3& p) const { return display::dot(normal, p) + offset; }
};

/// The intersection of half-spaces that one image's rays sweep. Rays of an MCOP projector are
/// whole lines whose horizontal and vertical wedges have different apexes (the emitter and
/// the virtual viewer); beyond an apex the line set is no longer convex, so the frustum only
/// claims the slab zMin < z < zMax between them and never culls a box reaching outside it.
struct Frustum {
    std::vector<HalfSpace> planes;
    double zMin = -std::numeric_limits<double>::infinity();
    double zMax = std::numeric_limits<double>::infinity();
};

/// Frusta of the images `tiles` of the display (every image when empty), from the rays
/// through the corners of each image: pinhole, orthographic and stereo cameras, MCOP
/// projectors and quilt views, whose rays are affine in the pixel, so the corner rays bound
/// them all. A lenticular panel gives one frustum per view (its camera through the panel
/// rectangle), whatever tiles says, since every view covers the panel. An endoscope, whose
/// rays come from a per-pixel lens function (no ray at the corners of its round image), gives
/// a pyramid around raycast::endoscopeRayCone, the cone that provably holds every pixel's ray.
std::vector<Frustum> tileFrusta(const display::DisplayModel& d,
                                const display::Camera* sceneCamera,
                                const std::vector<int>& tiles);

/// What a renderer keeps of the world: the union of the frusta, cut by every clip plane
/// (the light field's depth-range clip included).
class ViewVolume {
public:
    ViewVolume(std::vector<Frustum> frusta, std::vector<HalfSpace> clips);
    /// The display's frusta for those tiles and the scene's clip planes.
    static ViewVolume of(const display::DisplayModel& d, const display::Scene& scene,
                         const std::vector<int>& tiles);

    /// False only when the convex hull of the points provably misses the volume: every point
    /// outside one clip plane, or, for every frustum, outside one of its planes.
    bool mayIntersect(const std::array<Vec3, 8>& corners) const;
    /// Whether one point is inside (for tests and point queries).
    bool contains(const Vec3& p) const;

    const std::vector<Frustum>& frusta() const { return frusta_; }
    const std::vector<HalfSpace>& clips() const { return clips_; }

private:
    std::vector<Frustum> frusta_;
    std::vector<HalfSpace> clips_;
};

}  // namespace lightbox::loader
