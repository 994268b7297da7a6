/// @brief Every display's rays as one affine model per image, so a shader can set up any ray
/// from a few vectors: origin and direction are affine in the pixel centre (px + 0.5, py + 0.5).
#pragma once

#include "lightbox/display/DisplayModel.h"
#include "lightbox/raycast/Ray.h"

namespace lightbox::raycast {

/// ray(px, py): origin = o0 + ox * (px + 0.5) + oy * (py + 0.5),
///              dir = normalize(d0 + dx * (px + 0.5) + dy * (py + 0.5)), t from tMin.
/// Pinhole, orthographic, stereo, MCOP projector and quilt rays all have this form (the
/// pinhole direction, the projector's eq. 4 direction and the off-axis views are affine in the
/// pixel before normalisation). Lenticular panels do not: each subpixel picks its view's camera
/// (lenticularRay), so the shader derives those from the panel parameters instead.
struct RayFrame {
    Vec3 o0, ox, oy;
    Vec3 d0, dx, dy;
    double tMin = 0;  ///< 0 for cameras, -inf for MCOP lines through the screen
    Ray ray(double px, double py) const;
};

/// The frame of image `image` of a non-lenticular display (mono and stereo take the scene
/// camera unless the display fixes one). Throws std::invalid_argument for lenticular panels
/// or when a needed camera is missing.
RayFrame rayFrame(const display::DisplayModel& d, const display::Camera* sceneCamera, int image);

}  // namespace lightbox::raycast
