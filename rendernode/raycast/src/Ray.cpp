/// @brief Robust slab clipping: no 0/0 for axis-parallel rays or rays lying in a face.
#include "lightbox/raycast/Ray.h"

#include <algorithm>

namespace lightbox::raycast {

namespace {

// One slab; an exactly zero direction component is decided by position alone.
void clipAxis(double o, double d, double lo, double hi, double& t0, double& t1) {
    if (d == 0) {
        if (o < lo || o > hi) {
            t0 = kInfinity;
            t1 = -kInfinity;
        }
        return;
    }
    const double inv = 1.0 / d;
    double a = (lo - o) * inv;
    double b = (hi - o) * inv;
    if (a > b) std::swap(a, b);
    // max/min in this order keep t0/t1 unchanged if a or b were ever NaN (they cannot be
    // here: lo, hi, o are finite and inv is finite and non-zero).
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
}

}  // namespace

Interval clipToBox(Vec3 o, Vec3 d, Vec3 lo, Vec3 hi, Interval range) {
    double t0 = range.t0, t1 = range.t1;
    clipAxis(o.x, d.x, lo.x, hi.x, t0, t1);
    clipAxis(o.y, d.y, lo.y, hi.y, t0, t1);
    clipAxis(o.z, d.z, lo.z, hi.z, t0, t1);
    return {t0, t1};
}

Interval clipToHalfSpace(Vec3 o, Vec3 d, Vec3 n, double offset, Interval range) {
    const double num = dot(n, o) + offset;  // signed distance at t = 0
    const double den = dot(n, d);
    if (den == 0) {
        if (num < 0) return {kInfinity, -kInfinity};
        return range;
    }
    const double t = -num / den;
    if (den > 0) range.t0 = std::max(range.t0, t);
    else range.t1 = std::min(range.t1, t);
    return range;
}

}  // namespace lightbox::raycast
