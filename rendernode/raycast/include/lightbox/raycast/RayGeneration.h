/// @brief Ray set-up for every display model: pinhole, orthographic, stereo, MCOP light-field
/// projector (Agus et al. 2008 eq. 1, 2, 4), lenticular subpixel (the dynamic ray casting paper eq. 1-2) and quilt views.
#pragma once

#include "lightbox/display/DisplayModel.h"
#include "lightbox/raycast/Ray.h"

namespace lightbox::raycast {

using display::Camera;
using display::DisplayModel;

/// Orthonormal camera frame: right = forward x up, up = right x forward.
struct CameraBasis {
    Vec3 forward, right, up;
};
CameraBasis cameraBasis(const Camera& c);

/// Pixel (px, py) of a width x height image; centres at +0.5, row 0 at the top.
Ray pinholeRay(const Camera& c, int width, int height, double px, double py);
Ray orthographicRay(const Camera& c, int width, int height, double px, double py);
/// Either camera type through the same entry point.
Ray cameraRay(const Camera& c, int width, int height, double px, double py);
/// eye 0 is left, 1 is right; both pass through the centre camera's pixel on its focal plane
/// (the look-at distance), so zero parallax sits there.
Ray stereoRay(const Camera& c, double eyeSeparationMm, int eye, int width, int height,
              double px, double py);

/// Screen point S (z = 0) that pixel (px, py) of projector p lights.
Vec3 projectorScreenPoint(const display::LightFieldDisplay& d, int p, double px, double py);
/// The MCOP ray of Agus et al. 2008 eq. 4 through S: d = [(Sx-Ex)/Ez, (Sy-Vy)/Vz, -1], normalised.
/// Note appendix A of the seed writes (Vh - y)/Vd for the y term; only eq. 4's sign makes the
/// line pass through the virtual viewer, so eq. 4 is followed.
Ray projectorRay(const display::LightFieldDisplay& d, int p, double px, double py);

/// Agus et al. 2008 eq. 1 and 2: where world point P lands for projector p.
struct McopProjection {
    double sx = 0, sy = 0;        ///< screen position S
    double hx = 0, hy = 0, hz = 0;  ///< normalised projector coordinates, depth
};
McopProjection mcopProject(const display::LightFieldDisplay& d, int p, Vec3 point);

/// View index in [0, views) of subpixel s (0 R, 1 G, 2 B) of panel pixel (x, y): the phase of
/// the subpixel under its lens, split into equal slots (the dynamic ray casting paper section 3.2.1).
int lenticularViewIndex(const display::LenticularDisplay& d, int x, int y, int subpixel);
/// Camera offset of view v along the screen's x: (v - (views-1)/2) * dV, dV = dp*dis/gap, with
/// the sign flipped because a lens sends a subpixel right of its axis to the left.
double lenticularCameraX(const display::LenticularDisplay& d, int view);
/// The ray of subpixel s: from that view's camera (the dynamic ray casting paper eq. 1) through the subpixel's
/// point on the panel. Eq. 2 rotates a toed-in camera instead; the two agree at the panel
/// centre and this off-axis form keeps every view's zero parallax on the panel plane.
Ray lenticularRay(const display::LenticularDisplay& d, int x, int y, int subpixel);

/// Top-left pixel of view v's tile in the quilt image (row 0 at the top; view 0 bottom left).
void quiltTileOrigin(const display::QuiltDisplay& d, int view, int& x0, int& y0);
/// View v's camera sits on the line z = viewing distance at angle -cone/2 + v*cone/(views-1);
/// its rays pass through the screen rectangle (zero parallax on the screen).
Ray quiltRay(const display::QuiltDisplay& d, int view, double px, double py);

/// Ray of pixel (px, py) of image `image` of any display. Mono and stereo take the scene
/// camera (a mono display's own camera wins); subpixel matters only for lenticular panels.
/// The endoscope display takes the scene's endoscope camera (EndoscopeCamera.h) and gives an
/// empty ray outside its lens circle; it resolves the lens per call, so per-pixel loops
/// should build an EndoscopeLens once instead. An endoscope camera on any other display is
/// refused (std::invalid_argument).
Ray displayRay(const DisplayModel& d, const Camera* sceneCamera, int image, double px, double py,
               int subpixel = 1);

}  // namespace lightbox::raycast
