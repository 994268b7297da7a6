/// @brief Endoscope rays: the tilted view frame, the radial lens model and its inverse, the
/// forward projection and the bounding cone.
#include "lightbox/raycast/EndoscopeCamera.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lightbox::raycast {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

bool undistorted(const display::LensDistortion& k) { return k.k1 == 0 && k.k2 == 0; }

// An r with g(r) >= rho on the increasing branch (g(0) = 0 <= rho). With a fold, rFold is one
// (rho <= rhoMax <= g(rFold)); without one g grows without bound, so doubling finds one.
double upperBracket(const EndoscopeLens& lens, double rho) {
    if (std::isfinite(lens.rFold)) return lens.rFold;
    double hi = std::max(rho, 1.0);
    for (int i = 0; i < 200 && lensDistort(lens.distortion, hi) < rho; ++i) hi *= 2;
    return hi;
}

}  // namespace

double lensDistort(const display::LensDistortion& k, double r) {
    const double s = r * r;
    return r * (1.0 + s * (k.k1 + s * k.k2));
}

double lensDistortSlope(const display::LensDistortion& k, double r) {
    const double s = r * r;
    return 1.0 + s * (3.0 * k.k1 + s * 5.0 * k.k2);
}

double lensFoldRadius(const display::LensDistortion& k) {
    // g'(r) = 1 + 3 k1 s + 5 k2 s^2 with s = r^2; g'(0) = 1, so the fold is its first positive
    // root in s.
    double s = kInfinity;
    if (k.k2 == 0) {
        if (k.k1 < 0) s = -1.0 / (3.0 * k.k1);
    } else {
        const double a = 5.0 * k.k2, b = 3.0 * k.k1;
        const double disc = b * b - 4.0 * a;
        if (disc >= 0) {
            // Stable roots q / a and 1 / q (c = 1).
            const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b == 0 ? 1.0 : b));
            for (double root : {q / a, q != 0 ? 1.0 / q : kInfinity})
                if (root > 0 && root < s) s = root;
        }
    }
    return std::isfinite(s) ? std::sqrt(s) : kInfinity;
}

EndoscopeLens endoscopeLens(const display::Camera& c, int width, int height) {
    if (c.type != display::CameraType::Endoscope)
        throw std::invalid_argument("the endoscope display needs an endoscope camera");
    if (width <= 0 || height <= 0)
        throw std::invalid_argument("an endoscope image needs a positive size");
    EndoscopeLens l;
    l.eye = c.eye;
    // The same frame as cameraBasis, so view angle 0 gives the pinhole's basis bit for bit.
    l.axis = normalize(c.lookAt - c.eye);
    l.right = normalize(cross(l.axis, c.up));
    const Vec3 up0 = cross(l.right, l.axis);
    const double tilt = c.viewAngleDeg * kDegToRad;
    l.view = l.axis * std::cos(tilt) + up0 * std::sin(tilt);
    l.up = up0 * std::cos(tilt) - l.axis * std::sin(tilt);
    l.tanHalfFov = std::tan(0.5 * c.fovDeg * kDegToRad);
    l.distortion = c.distortion;
    l.rFold = lensFoldRadius(c.distortion);
    l.rhoMax = std::isfinite(l.rFold) ? std::min(1.0, lensDistort(c.distortion, l.rFold)) : 1.0;
    l.nearMm = c.nearMm;
    l.width = width;
    l.height = height;
    if (l.rhoMax == 1.0 || !std::isfinite(l.rFold)) {
        // Bisection keeps a bracket end with g(hi) >= rhoMax: hi rounds up.
        double lo = 0, hi = upperBracket(l, l.rhoMax);
        for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
            const double mid = 0.5 * (lo + hi);
            (lensDistort(c.distortion, mid) >= l.rhoMax ? hi : lo) = mid;
        }
        l.rMax = undistorted(c.distortion) ? 1.0 : hi;
    } else {
        l.rMax = l.rFold;
    }
    return l;
}

std::optional<double> lensUndistort(const EndoscopeLens& lens, double rho) {
    if (!(rho >= 0) || rho > lens.rhoMax) return std::nullopt;
    if (rho == 0 || undistorted(lens.distortion)) return rho;
    const auto& k = lens.distortion;
    double lo = 0, hi = upperBracket(lens, rho);
    double r = std::min(rho, hi);
    for (int i = 0; i < 100; ++i) {
        const double f = lensDistort(k, r) - rho;
        if (f == 0) return r;
        (f > 0 ? hi : lo) = r;
        const double slope = lensDistortSlope(k, r);
        double next = slope > 0 ? r - f / slope : lo - 1;
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // Newton left the bracket
        if (std::abs(next - r) <= 1e-15 * std::max(1.0, r)) return next;
        r = next;
    }
    return r;
}

void endoscopeImagePoint(const EndoscopeLens& lens, double px, double py, double& x, double& y) {
    x = 2.0 * (px + 0.5) / lens.width - 1.0;
    // Square pixels: y is normalised by the half-width too (1.0 exactly on a square image).
    y = (1.0 - 2.0 * (py + 0.5) / lens.height) * (double(lens.height) / lens.width);
}

std::optional<Ray> endoscopeRay(const EndoscopeLens& lens, double px, double py) {
    double x = 0, y = 0;
    endoscopeImagePoint(lens, px, py, x, y);
    const double rho = std::sqrt(x * x + y * y);
    if (!(rho <= lens.rhoMax)) return std::nullopt;
    if (!undistorted(lens.distortion) && rho > 0) {
        const auto r = lensUndistort(lens, rho);
        if (!r) return std::nullopt;
        const double scale = *r / rho;
        x *= scale;
        y *= scale;
    }
    // The operation order of pinholeRay, so the undistorted, untilted case matches it exactly.
    const double lx = x * lens.tanHalfFov, ly = y * lens.tanHalfFov;
    return Ray{lens.eye, normalize(lens.view + lens.right * lx + lens.up * ly), lens.nearMm,
               kInfinity};
}

std::optional<Ray> endoscopeRay(const display::Camera& c, int width, int height, double px,
                                double py) {
    return endoscopeRay(endoscopeLens(c, width, height), px, py);
}

std::optional<std::array<double, 2>> endoscopeProject(const EndoscopeLens& lens, Vec3 dir) {
    const double z = dot(dir, lens.view);
    if (!(z > 0)) return std::nullopt;
    const double xu = dot(dir, lens.right) / (z * lens.tanHalfFov);
    const double yu = dot(dir, lens.up) / (z * lens.tanHalfFov);
    const double r = std::sqrt(xu * xu + yu * yu);
    if (r > lens.rFold) return std::nullopt;  // the folded branch is not imaged
    const double rho = lensDistort(lens.distortion, r);
    if (rho > lens.rhoMax) return std::nullopt;
    const double scale = r > 0 ? rho / r : 1.0;
    const double x = xu * scale, y = yu * scale;
    const double px = 0.5 * (x + 1.0) * lens.width - 0.5;
    const double py = 0.5 * (1.0 - y * (double(lens.width) / lens.height)) * lens.height - 0.5;
    return std::array<double, 2>{px, py};
}

bool RayCone::contains(Vec3 p) const {
    const Vec3 v = p - apex;
    const double len = length(v);
    return len == 0 || dot(v, axis) >= len * cosHalfAngle;
}

bool RayCone::mayIntersectBox(Vec3 lo, Vec3 hi) const {
    const Vec3 c = (lo + hi) * 0.5;
    const double s = 0.5 * length(hi - lo);
    const Vec3 v = c - apex;
    const double dist = length(v);
    if (dist <= s) return true;  // the apex is in the sphere
    const double along = dot(v, axis);
    if (along < -s) return false;  // behind the apex: every ray goes forwards (halfAngle < 90)
    const double angle = std::acos(std::clamp(along / dist, -1.0, 1.0));
    // 1e-12 rad covers acos/asin rounding; the sphere already over-covers the box.
    return angle <= halfAngleRad + std::asin(std::min(1.0, s / dist)) + 1e-12;
}

RayCone endoscopeRayCone(const EndoscopeLens& lens) {
    RayCone c;
    c.apex = lens.eye;
    c.axis = lens.view;
    // rMax is rounded up; the margin covers atan's and the ray's own rounding (1e-9 rad is
    // far above double error and far below a pixel).
    c.halfAngleRad = std::atan(lens.rMax * lens.tanHalfFov) + 1e-9;
    c.cosHalfAngle = std::cos(c.halfAngleRad);
    c.tMin = lens.nearMm;
    return c;
}

double endoscopeSmallestPixelAngle(const EndoscopeLens& lens) {
    const double T = lens.tanHalfFov, pixel = 2.0 / lens.width;
    double best = T * pixel;  // at the centre, radial and tangential agree
    constexpr int kSamples = 256;
    for (int i = 1; i <= kSamples; ++i) {
        const double r = lens.rMax * i / kSamples;
        const double rho = lensDistort(lens.distortion, r);
        const double slope = lensDistortSlope(lens.distortion, r);
        const double q = 1.0 + r * r * T * T;
        if (slope > 0) best = std::min(best, pixel * T / (q * slope));        // radial
        if (rho > 0) best = std::min(best, pixel * r * T / (rho * std::sqrt(q)));  // tangential
    }
    return best;
}

}  // namespace lightbox::raycast
