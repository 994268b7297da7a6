/// @brief Linked MPR sections: three orthogonal planes through the endoscope tip, their mutual
/// intersection lines, and the cut of the endoscope's view cone with each plane.
#pragma once

#include "lightbox/display/Vec3.h"

#include <array>
#include <optional>
#include <string>

namespace lightbox::mpr {

using display::Vec3;

/// The endoscope as the scene's endoscope camera describes it, in world (patient LPS) mm.
struct EndoscopeView {
    Vec3 eye;                 ///< the tip
    Vec3 axis{0, 0, 1};       ///< scope axis (look_at - eye); need not be unit
    Vec3 up{0, -1, 0};        ///< towards the image top; need not be orthogonal to axis
    double fovDeg = 90;       ///< full angle across the image width, undistorted
    double viewAngleDeg = 0;  ///< the view direction's tilt from the axis towards up
    double k1 = 0, k2 = 0;    ///< radial distortion r -> r (1 + k1 r^2 + k2 r^4)
    double nearMm = 0;        ///< near clip along the view direction

    /// Unit view direction: the axis turned by viewAngleDeg towards up.
    Vec3 viewDirection() const;
    /// Half-angle of the cone the round image sees (SCENE.md, endoscope camera): the ray at the
    /// lens circle's edge, whose undistorted radius u solves u (1 + k1 u^2 + k2 u^4) = 1 on the
    /// model's increasing branch (or is its first fold where it never reaches 1), lies at
    /// atan(u tan(fov/2)) from the view direction. Throws std::invalid_argument for a fov
    /// outside (0, 180).
    double halfAngleRad() const;
};

enum class SectionKind { Axial, Coronal, Sagittal };
const char* sectionName(SectionKind kind);  ///< "axial", "coronal", "sagittal"

/// A section plane through `origin` with in-plane unit axes u (image right) and v (image down)
/// and normal u x v.
struct SectionPlane {
    SectionKind kind = SectionKind::Axial;
    Vec3 origin, u{1, 0, 0}, v{0, 1, 0};
    Vec3 normal() const { return display::cross(u, v); }
};

/// The three orthogonal sections through `tip`, in the radiological layout (patient LPS):
/// axial u = +L, v = +P (seen from the feet); coronal u = +L, v = +I (seen from the front);
/// sagittal u = +P, v = +I (seen from the patient's left). `rotation` (row-major 3x3, applied
/// to all three frames' axes) turns them together about the tip; it must be a rotation.
std::array<SectionPlane, 3> sectionPlanes(Vec3 tip,
                                          const std::array<double, 9>& rotation = {1, 0, 0, 0, 1, 0, 0, 0, 1});

/// In-plane coordinates (mm along u, v from the origin) of a world point's projection.
std::array<double, 2> planeCoordinates(const SectionPlane& plane, Vec3 p);

/// The unit in-plane direction (along u, v) of the line where `other` cuts `plane`, or nothing
/// where they are parallel. Both pass through the tip, so the line does too.
std::optional<std::array<double, 2>> intersectionDirection(const SectionPlane& plane,
                                                           const SectionPlane& other);

/// The cut of the view cone (apex at the eye, axis the view direction, halfAngleRad()) with a
/// plane through the eye: a wedge between the rays at in-plane angles theta0 <= theta1
/// (radians from u towards v), or nothing where the plane misses the cone but at its apex.
/// The closed form: with a = d.u, b = d.v, rho = |(a, b)| and phi = atan2(b, a), a direction
/// at angle theta is inside iff rho cos(theta - phi) >= cos(alpha), so the edges are
/// phi -+ acos(cos(alpha) / rho). Where the plane contains the view direction the wedge is the
/// full angle 2 alpha about it. The near clip starts each edge at nearMm / cos(edge, d).
struct FrustumCut {
    double theta0 = 0, theta1 = 0;
    double nearAlongEdge = 0;  ///< mm from the eye where each edge meets the near plane
};
std::optional<FrustumCut> frustumCut(const SectionPlane& plane, const EndoscopeView& view);

}  // namespace lightbox::mpr
