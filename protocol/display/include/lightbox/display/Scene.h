/// @brief The scene a render node draws: placement, camera, mode, transfer function, clipping,
/// quality. Schema and defaults: protocol/display/SCENE.md.
#pragma once

#include "lightbox/display/DisplayModel.h"

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace lightbox::display {

enum class RenderMode { Dvr, Mip, Xray, Iso, Labels, Endoscopy };

std::string_view renderModeName(RenderMode mode);

/// One control point of a piecewise-linear transfer function over real scalar values.
struct TfPoint {
    double value = 0;
    std::array<double, 4> rgba{0, 0, 0, 0};
};

/// Either a preset name (config/presets/<name>.json) or inline points; points win.
struct TransferFunctionSpec {
    std::string preset;
    std::vector<TfPoint> points;
};

struct WindowLevel {
    double center = 0;
    double width = 1;
};

/// Keeps the half-space dot(normal, p) + offset >= 0 of world mm.
struct ClipPlane {
    Vec3 normal{0, 0, 1};
    double offset = 0;
};

/// Pixel-space coherence (SCENE.md): rays at the corners of tile x tile blocks, bilinear fill
/// where the corners agree within the tolerances. Off unless given: a knob for moving views,
/// not for still frames.
struct PixelCoherence {
    bool enabled = false;
    int tile = 8;
    double colorTolerance = 0.03;   ///< per RGBA channel of the premultiplied colour
    double depthToleranceMm = 1.0;  ///< between hit depths
    double valueTolerance = std::numeric_limits<double>::infinity();  ///< grey modes' value
};

struct Quality {
    double stepVoxels = 0.5;         ///< step in voxels of the level sampled
    double lodBias = 0;              ///< added to the LOD level the display rule gives
    double earlyTermination = 0.99;  ///< stop compositing once opacity reaches this
    PixelCoherence pixelCoherence;
};

/// Phong terms; the light is a headlight along the view ray.
struct Shading {
    double ambient = 0.25, diffuse = 0.65, specular = 0.3, shininess = 24;
};

/// DVR opacity modulation (Rheingans and Ebert 2001, as cited by Agus et al. 2009 [5]):
/// alpha *= kc + ks * x^ke. Boundary enhancement: x = |grad f| / gradientScale, clamped to 1.
/// View-dependent transparency: x = 1 - |n . v|, so faces turned to the viewer fade and
/// silhouettes stay. Disabled unless given.
struct OpacityModulation {
    bool enabled = false;
    double kc = 1, ks = 0, ke = 1;
    double gradientScale = 100;  ///< real units per mm at which boundary enhancement saturates
};

struct IsoSurface {
    double value = 300;
    std::array<double, 3> color{0.9, 0.85, 0.78};
};

/// Endoscopy's foreground: the first crossing of `threshold` (real units) along each ray, the
/// inner wall of the cavity the tip sits in (air against mucosa at -500 HU in CT).
struct Foreground {
    double threshold = -500;
    std::array<double, 3> color{0.86, 0.55, 0.5};
};

/// Endoscopy's background object (Neubauer et al. 2004, section 4.2.2-4.2.3): the surface of
/// a labelled structure, where its signed distance field (mm, negative inside) crosses
/// thresholdMm (0: the smoothed mask's surface; positive grows it), seen through the
/// semi-transparent foreground.
struct BackgroundObject {
    std::uint32_t label = 0;
    std::array<double, 3> color{0.85, 0.2, 0.2};
    double thresholdMm = 0;
    bool visible = true;
};

/// The foreground's opacity over a background object dz mm behind it along the ray (section
/// 4.2.4): a(dz) = far - (far - near) exp(-dz / distanceMm), rising from `near` at contact to
/// `far` far behind, so close structures show through most.
struct Fusion {
    double opacityNear = 0.25;
    double opacityFar = 0.9;
    double distanceMm = 10;
    double opacity(double dz) const;
};

struct LabelStyle {
    std::uint32_t id = 0;
    std::array<double, 4> rgba{1, 1, 1, 1};
    bool visible = true;
};

struct Scene {
    RenderMode mode = RenderMode::Dvr;
    std::optional<Camera> camera;  ///< used by mono and stereo displays
    Mat4 model;                    ///< volume patient LPS mm -> world mm
    TransferFunctionSpec transferFunction{"ct-soft-tissue", {}};
    std::optional<WindowLevel> window;  ///< grey mapping of MIP/X-ray; absent: image range
    std::vector<ClipPlane> clipPlanes;
    Quality quality;
    Shading shading;
    OpacityModulation boundaryEnhancement;
    OpacityModulation viewDependentTransparency;
    IsoSurface iso;
    Foreground foreground;
    std::vector<BackgroundObject> background;  ///< endoscopy only
    Fusion fusion;
    std::vector<LabelStyle> labels;  ///< overrides of the store's label table
};

Camera parseCamera(const nlohmann::json& j, const std::string& source);
Scene parseScene(const nlohmann::json& j, const std::string& source);
Scene parseSceneText(const std::string& text, const std::string& source);
Scene loadScene(const std::filesystem::path& path);
/// Transfer-function points from a preset file's JSON ({"name", "points": [...]}).
std::vector<TfPoint> parseTransferFunctionPoints(const nlohmann::json& j,
                                                 const std::string& source);

}  // namespace lightbox::display
