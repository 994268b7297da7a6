/// @brief Display descriptions (config/displays/*.json): monitors, stereo, MCOP light field,
/// lenticular and quilt panels. Display frame of Agus et al. 2008: screen centre, x right, y up, z out.
#pragma once

#include "lightbox/display/Vec3.h"

#include <nlohmann/json_fwd.hpp>

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::display {

/// A display or scene description that cannot be used. what() is one line naming the source.
class ConfigError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

enum class CameraType { Pinhole, Orthographic, Endoscope };

/// Polynomial radial lens distortion: a point at undistorted normalised radius r (1 at the
/// image edge) lands at r (1 + k1 r^2 + k2 r^4) on the image; k1 < 0 is barrel distortion.
struct LensDistortion {
    double k1 = 0, k2 = 0;
};

/// Look-at camera in world mm: image right = forward x up, image up = right x forward.
/// An endoscope's scope axis is look_at - eye; its view direction is the axis tilted by
/// viewAngleDeg towards up (an angled scope), and the image rotates with it.
struct Camera {
    CameraType type = CameraType::Pinhole;
    Vec3 eye{0, 0, 1000};
    Vec3 lookAt{0, 0, 0};
    Vec3 up{0, 1, 0};
    double fovYDeg = 30;     ///< pinhole: full vertical angle
    double heightMm = 300;   ///< orthographic: full height of the view in world mm
    double fovDeg = 90;      ///< endoscope: full angle across the undistorted image width
    double viewAngleDeg = 0; ///< endoscope: 0, 30, 45 or 70
    LensDistortion distortion;  ///< endoscope
    double nearMm = 0;       ///< endoscope: rays start this far (mm along the ray) from the eye
};

enum class DisplayKind { Mono, Stereo, LightField, Lenticular, Quilt, Endoscope };

/// A plain window or image; its camera comes from the scene unless the display fixes one.
struct MonoDisplay {
    int width = 256, height = 256;
    std::optional<Camera> camera;
};

/// A round endoscope image (square, the lens circle inscribed): the scene's endoscope
/// camera, pixels outside the lens circle black with no ray.
struct EndoscopeDisplay {
    int width = 512, height = 512;
};

/// Two off-axis views sharing the scene camera's focal plane (at its look-at distance).
struct StereoDisplay {
    int width = 1920, height = 1080;
    double eyeSeparationMm = 65;
};

/// One emitter of Agus et al. 2008: pinhole at E projecting onto z = 0; its image is the rectangle
/// [imageMin, imageMax] of (S - E).xy on the screen (R-, R+ of eq. 2).
struct Projector {
    Vec3 emitter;
    double imageMinX = 0, imageMinY = 0, imageMaxX = 0, imageMaxY = 0;
};

/// How projector images are packed onto DVI channels (Agus et al. 2009 section 4.1).
struct DviLayout {
    int outputs = 0, width = 0, height = 0;
    int tileColumns = 0, tileRows = 0;
    int headerRows = 0;  ///< rows at the top carrying the colour-coded projector ids

    /// Projector images one set of DVI frames carries; a light field of more projectors is
    /// sent in successive batches (Agus et al. 2008 Fig. 6).
    int projectorsPerFrame() const { return outputs * tileColumns * tileRows; }
};

/// Horizontal-parallax light field of projectors behind a holographic screen (Agus et al. 2008).
struct LightFieldDisplay {
    int projectorWidth = 320, projectorHeight = 240;
    std::vector<Projector> projectors;
    double viewerHeightMm = 0;       ///< V_y of eq. 1, 4
    double viewerDistanceMm = 1000;  ///< V_z of eq. 1, 4
    double screenWidthMm = 500, screenHeightMm = 375;
    double pixelSizeMm = 1.25;  ///< s0 of eq. 3
    double beamAngleDeg = 0.8;  ///< Phi of eq. 3
    double fieldOfViewDeg = 50;
    double depthRangeMm = 0;  ///< clip |z| beyond this (0: no depth clip)
    DviLayout dvi;
};

/// Lenticular multiview panel (the dynamic ray casting paper section 3.2): vertical or slanted lenses over an LCD.
struct LenticularDisplay {
    int width = 2560, height = 1440;
    double pixelPitchMm = 0.108;  ///< dp
    double lensPitchMm = 0.991;   ///< pitch
    double gapMm = 2.5;           ///< lens to LCD
    int views = 9;
    double viewingDistanceMm = 500;  ///< dis
    double slant = 0;                ///< lens slant: horizontal px shift per px row (tan)
    double offsetPx = 0;             ///< horizontal phase of the lens array, pixels
};

/// Looking-Glass-style quilt: views tiled columns x rows, view 0 (leftmost) at the bottom left.
struct QuiltDisplay {
    int views = 45, columns = 5, rows = 9;
    int viewWidth = 819, viewHeight = 455;
    double screenWidthMm = 150, screenHeightMm = 83.4;
    double viewingDistanceMm = 400;
    double viewConeDeg = 40;
};

/// Where one projector's image travels: which batch of DVI frames, which output, and the
/// tile's top-left pixel in that output's frame (below the header rows).
struct DviTile {
    int batch = 0, output = 0, tile = 0;
    int x = 0, y = 0;
};
/// Projectors fill tiles in order: output 0's tiles row by row, then output 1, ...; a light
/// field with more projectors than one frame set carries goes on in the next batch.
DviTile dviTile(const LightFieldDisplay& d, int projector);

struct DisplayModel {
    std::string name;
    DisplayKind kind = DisplayKind::Mono;
    MonoDisplay mono;
    StereoDisplay stereo;
    LightFieldDisplay lightField;
    LenticularDisplay lenticular;
    QuiltDisplay quilt;
    EndoscopeDisplay endoscope;

    /// Images the display consumes: 1, 2, projectors, 1 interleaved panel, or quilt views.
    int imageCount() const;
    int imageWidth() const;
    int imageHeight() const;
};

std::string_view displayKindName(DisplayKind kind);

/// Parses a display description; source names it in error messages.
DisplayModel parseDisplay(const nlohmann::json& j, const std::string& source);
DisplayModel parseDisplayText(const std::string& text, const std::string& source);
DisplayModel loadDisplay(const std::filesystem::path& path);

}  // namespace lightbox::display
