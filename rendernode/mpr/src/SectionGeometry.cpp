#include "lightbox/mpr/SectionGeometry.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace lightbox::mpr {

using display::cross;
using display::dot;
using display::length;
using display::normalize;

namespace {
constexpr double kDeg = M_PI / 180.0;

Vec3 rotate(const std::array<double, 9>& r, Vec3 a) {
    return {r[0] * a.x + r[1] * a.y + r[2] * a.z, r[3] * a.x + r[4] * a.y + r[5] * a.z,
            r[6] * a.x + r[7] * a.y + r[8] * a.z};
}
}  // namespace

Vec3 EndoscopeView::viewDirection() const {
    if (!(length(axis) > 0)) throw std::invalid_argument("the endoscope axis is zero");
    const Vec3 a = normalize(axis);
    Vec3 u = up - a * dot(up, a);
    if (!(length(u) > 1e-9 * length(up))) throw std::invalid_argument("up is parallel to the scope axis");
    u = normalize(u);
    const double t = viewAngleDeg * kDeg;
    return a * std::cos(t) + u * std::sin(t);
}

double EndoscopeView::halfAngleRad() const {
    if (!(fovDeg > 0 && fovDeg < 180)) throw std::invalid_argument("fov_deg must lie in (0, 180)");
    const auto g = [&](double r) { return r * (1 + k1 * r * r + k2 * r * r * r * r); };
    // The lens model's first fold: the smallest s = r^2 > 0 with 1 + 3 k1 s + 5 k2 s^2 = 0.
    double fold = std::numeric_limits<double>::infinity();
    if (k2 == 0) {
        if (k1 < 0) fold = std::sqrt(-1 / (3 * k1));
    } else {
        const double disc = 9 * k1 * k1 - 20 * k2;
        if (disc >= 0)
            for (double sign : {-1.0, 1.0}) {
                const double s = (-3 * k1 + sign * std::sqrt(disc)) / (10 * k2);
                if (s > 0) fold = std::min(fold, std::sqrt(s));
            }
    }
    // Rays come from the increasing branch only: the lens circle's edge is g^-1(1), or the
    // fold where g never reaches 1 (a smaller image circle).
    double rMax = fold;
    if (!(std::isfinite(fold) && g(fold) < 1)) {
        double lo = 0, hi = std::isfinite(fold) ? fold : 1;
        while (!std::isfinite(fold) && g(hi) < 1) hi *= 2;
        for (int i = 0; i < 100; ++i) {
            const double m = 0.5 * (lo + hi);
            (g(m) < 1 ? lo : hi) = m;
        }
        rMax = 0.5 * (lo + hi);
    }
    return std::atan(rMax * std::tan(0.5 * fovDeg * kDeg));
}

const char* sectionName(SectionKind kind) {
    switch (kind) {
    case SectionKind::Axial: return "axial";
    case SectionKind::Coronal: return "coronal";
    case SectionKind::Sagittal: return "sagittal";
    }
    return "?";
}

std::array<SectionPlane, 3> sectionPlanes(Vec3 tip, const std::array<double, 9>& r) {
    const Vec3 L{1, 0, 0}, P{0, 1, 0}, I{0, 0, -1};
    const Vec3 rl = rotate(r, L), rp = rotate(r, P), ri = rotate(r, I);
    for (const Vec3& a : {rl, rp, ri})
        if (std::abs(length(a) - 1) > 1e-6) throw std::invalid_argument("the section rotation is not a rotation");
    if (std::abs(dot(rl, rp)) > 1e-6 || std::abs(dot(rl, ri)) > 1e-6 || std::abs(dot(rp, ri)) > 1e-6 ||
        dot(cross(rl, rp), ri) > 0)  // L x P = S = -I in LPS: a proper rotation keeps the sign
        throw std::invalid_argument("the section rotation is not a rotation");
    return {SectionPlane{SectionKind::Axial, tip, rl, rp},
            SectionPlane{SectionKind::Coronal, tip, rl, ri},
            SectionPlane{SectionKind::Sagittal, tip, rp, ri}};
}

std::array<double, 2> planeCoordinates(const SectionPlane& plane, Vec3 p) {
    const Vec3 d = p - plane.origin;
    return {dot(d, plane.u), dot(d, plane.v)};
}

std::optional<std::array<double, 2>> intersectionDirection(const SectionPlane& plane,
                                                           const SectionPlane& other) {
    const Vec3 line = cross(plane.normal(), other.normal());
    const double a = dot(line, plane.u), b = dot(line, plane.v), n = std::hypot(a, b);
    if (!(n > 1e-9)) return std::nullopt;
    return std::array<double, 2>{a / n, b / n};
}

std::optional<FrustumCut> frustumCut(const SectionPlane& plane, const EndoscopeView& view) {
    const Vec3 d = view.viewDirection();
    const double alpha = view.halfAngleRad();
    const double a = dot(d, plane.u), b = dot(d, plane.v), rho = std::hypot(a, b);
    const double c = std::cos(alpha);
    if (!(rho > c)) return std::nullopt;  // the plane meets the cone at its apex only
    const double phi = std::atan2(b, a), half = std::acos(std::min(1.0, c / rho));
    FrustumCut cut;
    cut.theta0 = phi - half;
    cut.theta1 = phi + half;
    // Each edge makes the angle alpha with d (it lies on the cone): near / cos(alpha) along it.
    cut.nearAlongEdge = view.nearMm > 0 ? view.nearMm / c : 0;
    return cut;
}

}  // namespace lightbox::mpr
