/// @brief The endoscope's ray model (Neubauer et al. 2004, section 4.4): an angled scope, a
/// wide-angle lens with polynomial radial distortion, a round image; per-pixel rays, the
/// forward projection, and a cone that provably holds every ray (for culling).
#pragma once

#include "lightbox/display/DisplayModel.h"
#include "lightbox/raycast/Ray.h"

#include <array>
#include <optional>

namespace lightbox::raycast {

/// Image radius of undistorted normalised radius r: g(r) = r (1 + k1 r^2 + k2 r^4).
double lensDistort(const display::LensDistortion& k, double r);
/// g'(r) = 1 + 3 k1 r^2 + 5 k2 r^4.
double lensDistortSlope(const display::LensDistortion& k, double r);
/// The first r > 0 where g'(r) = 0: g is increasing on [0, rFold] and folds back beyond it.
/// +inf when g' > 0 for every r > 0 (k1, k2 >= 0, or no positive root).
double lensFoldRadius(const display::LensDistortion& k);

/// Everything a pixel's ray needs, resolved once per camera and image size (a uniform block
/// for the GPU). Normalised image coordinates: x right, y up, 1 at the image edge (half the
/// width), centre of the image at 0; rho = |(x, y)|.
struct EndoscopeLens {
    Vec3 eye;
    Vec3 view;   ///< the view direction: the scope axis tilted by the view angle towards up
    Vec3 right;  ///< image right: axis x up, normalised (the tilt is about it)
    Vec3 up;     ///< image up: right x view
    Vec3 axis;   ///< the scope axis, normalize(look_at - eye)
    double tanHalfFov = 1;  ///< tan(fov_deg / 2): undistorted r = 1 at the image edge
    display::LensDistortion distortion;
    /// Pixels with rho above this have no ray: 1 (the lens circle) or, where the distortion
    /// folds inside the image, the fold's image radius g(rFold) < 1.
    double rhoMax = 1;
    double rFold = kInfinity;  ///< lensFoldRadius(distortion)
    /// Undistorted radius of rhoMax, rounded up: every pixel's r is at most this.
    double rMax = 1;
    double nearMm = 0;
    int width = 0, height = 0;
};

/// Throws std::invalid_argument unless c is an endoscope camera and width, height > 0.
EndoscopeLens endoscopeLens(const display::Camera& c, int width, int height);

/// The undistorted radius r with g(r) = rho on the increasing branch [0, rFold]: safeguarded
/// Newton (bisection when a step leaves the bracket), so it converges even where g' -> 0 at
/// the fold. Empty when rho > rhoMax or rho < 0.
std::optional<double> lensUndistort(const EndoscopeLens& lens, double rho);

/// Normalised image coordinates of pixel position (px, py) (pixel centres at +0.5, row 0 at the
/// top): x = 2 (px + 0.5) / width - 1, y = 1 - 2 (py + 0.5) / height.
void endoscopeImagePoint(const EndoscopeLens& lens, double px, double py, double& x, double& y);

/// The ray of pixel (px, py): from the eye (t from nearMm, along the ray) through the
/// undistorted image point. Empty (no ray) outside the lens circle, rho > rhoMax. With view
/// angle 0 and k1 = k2 = 0 this is pinholeRay with fov_y_deg = fov_deg on the square image.
std::optional<Ray> endoscopeRay(const EndoscopeLens& lens, double px, double py);
std::optional<Ray> endoscopeRay(const display::Camera& c, int width, int height, double px,
                                double py);

/// Forward model: the pixel position (px, py) where direction `dir` (any length) from the eye
/// is imaged; empty behind the image plane or outside rhoMax.
std::optional<std::array<double, 2>> endoscopeProject(const EndoscopeLens& lens, Vec3 dir);

/// A cone holding every ray of the camera: points apex + t d with t >= tMin and
/// angle(d, axis) <= halfAngleRad. halfAngleRad = atan(rMax * tanHalfFov) plus a margin that
/// covers rounding, so it never under-states the angle of any pixel's ray (the image's
/// corner rays do not bound a distorted or round image). halfAngleRad < pi / 2.
struct RayCone {
    Vec3 apex;
    Vec3 axis;  ///< unit
    double halfAngleRad = 0;
    double cosHalfAngle = 1;
    double tMin = 0;
    /// Whether point p lies in the cone (the apex counts).
    bool contains(Vec3 p) const;
    /// Whether the box [lo, hi] may meet the cone: false only when it provably does not. The
    /// test is the box's circumscribed sphere (centre c, radius s) against the cone: it misses
    /// when the angle from the axis to c exceeds halfAngle + asin(s / |c - apex|), or the
    /// sphere lies wholly behind the apex's plane across the axis (a cone under 90 degrees).
    /// tMin is ignored (conservative). Culling bricks by it never drops one a ray meets.
    bool mayIntersectBox(Vec3 lo, Vec3 hi) const;
};
RayCone endoscopeRayCone(const EndoscopeLens& lens);

/// The smallest angle (radians) between the rays of two neighbouring pixels anywhere inside
/// the lens circle, sampled over the radius: the level-of-detail footprint of one pixel is
/// this times the distance from the eye.
double endoscopeSmallestPixelAngle(const EndoscopeLens& lens);

}  // namespace lightbox::raycast
