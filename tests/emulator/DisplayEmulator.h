/// @brief A software HoloVizio: decodes DVI frames back into projector images (checking every
/// header) and reconstructs what a viewer at V sees through the horizontal-parallax screen.
#pragma once

#include "lightbox/display/DisplayModel.h"
#include "lightbox/dvi/DviFrame.h"
#include "lightbox/dvi/Rgba8Image.h"

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <vector>

namespace lightbox::emulator {

using display::Vec3;

/// A frame set the display would reject: undecodable frame, header that does not match where
/// display::dviTile puts projectors, mixed epochs, missing or repeated projectors.
class EmulatorError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct DecodedLightField {
    std::uint64_t epoch = 0;
    std::vector<dvi::Rgba8Image> projectors;  ///< index = projector id
};

/// Decodes one epoch's DVI frames (any order; every batch and channel of the display) with the
/// full checksum, and checks each header: one epoch, each (batch, channel) once, tile t naming
/// the projector dviTile puts there (empty where none), every projector exactly once.
DecodedLightField decodeLightField(const display::DisplayModel& d,
                                   const std::vector<dvi::Rgba8Image>& frames);

/// What a viewer sees: linear 0..255 RGB per pixel, and whether any beam reached it.
struct ViewerImage {
    int width = 0, height = 0;
    std::vector<std::array<double, 3>> rgb;
    std::vector<std::uint8_t> covered;
    const std::array<double, 3>& at(int x, int y) const { return rgb[std::size_t(y) * width + x]; }
};

/// The holographic screen of Agus et al. 2009 section 2 / Agus et al. 2008 section 3. Horizontally it passes
/// each projector's beam on along its own line (emitter E through screen point S), spread by
/// the beam angle: towards a viewer at V the screen point S shows the projectors whose beams
/// head to V, weighted by a tent of half-width `beamAngleDeg` in the angle between beam and the
/// direction S -> V, normalised (the overlapping profiles of Agus et al. 2009 give a homogeneous
/// light). Vertically it scatters widely: the row seen at S is the one the projector put
/// there, whatever the viewer's height. Projector pixel of S: the inverse of
/// raycast::projectorScreenPoint (emitter + image rectangle), sampled bilinearly.
class ScreenEmulator {
public:
    /// beamAngleDeg <= 0 takes the display's beam angle (Phi of Agus et al. 2008 eq. 3).
    ScreenEmulator(const display::LightFieldDisplay& d, std::vector<dvi::Rgba8Image> projectors,
                   double beamAngleDeg = 0);

    /// RGB (0..255) leaving screen point (sx, sy, 0) towards the viewer at v; nullopt when no
    /// beam reaches v from there (outside the field of view or the projector images).
    std::optional<std::array<double, 3>> radiance(double sx, double sy, Vec3 v) const;

    /// A pinhole camera's view of the screen: each pixel's ray (raycast::pinholeRay) meets the
    /// screen plane at S, which shows radiance(S, camera.eye).
    ViewerImage view(const display::Camera& camera, int width, int height) const;

    /// Continuous pixel coordinates (centres at +0.5 -> integer + 0.5) of projector p at S:
    /// u * width, v * height with u, v in [0, 1] across the image rectangle.
    void projectorPixel(int p, double sx, double sy, double& px, double& py) const;

private:
    display::LightFieldDisplay display_;
    std::vector<dvi::Rgba8Image> projectors_;
    double beamRad_ = 0;
};

}  // namespace lightbox::emulator
