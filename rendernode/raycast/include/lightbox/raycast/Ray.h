/// @brief A world-space ray segment (mm) and its clipping against boxes and half-spaces.
#pragma once

#include "lightbox/display/Vec3.h"

#include <limits>

namespace lightbox::raycast {

using display::Vec3;

inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// Points origin + t * dir for t in [tMin, tMax]; dir is a unit vector, so t is in mm.
/// MCOP rays are whole lines (tMin = -inf): the screen pixel S sits mid-scene. An empty range
/// (tMax < tMin) is a pixel without a ray: outside an endoscope's lens circle.
struct Ray {
    Vec3 origin;
    Vec3 dir{0, 0, -1};
    double tMin = 0;
    double tMax = kInfinity;
    bool empty() const { return !(tMin <= tMax); }
};

/// A parameter interval; empty when t0 > t1.
struct Interval {
    double t0 = 0;
    double t1 = -1;
    bool empty() const { return !(t0 <= t1); }
};

/// Slab clip of the line o + t d against [lo, hi], intersected with [t0, t1].
/// Axes where d is exactly 0 are tested by position (inclusive), so axis-parallel rays and
/// rays lying in a face never divide 0 by 0; the result never holds NaN.
Interval clipToBox(Vec3 o, Vec3 d, Vec3 lo, Vec3 hi, Interval range);

/// Keeps the part of the line where dot(n, o + t d) + offset >= 0.
Interval clipToHalfSpace(Vec3 o, Vec3 d, Vec3 n, double offset, Interval range);

}  // namespace lightbox::raycast
