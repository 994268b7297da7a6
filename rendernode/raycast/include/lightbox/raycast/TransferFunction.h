/// @brief Piecewise-linear RGBA transfer function over real scalar values, and its presets.
#pragma once

#include "lightbox/display/Scene.h"

#include <array>
#include <filesystem>
#include <vector>

namespace lightbox::raycast {

struct Rgba {
    double r = 0, g = 0, b = 0, a = 0;
};

/// Alpha is the opacity of one reference step (one level-0 voxel); the renderer corrects it
/// for its actual step. Outside the points the end values hold. Two points at the same value
/// make a step, so a one-value spike is representable and never divides by zero.
class TransferFunction {
public:
    TransferFunction() = default;
    /// Throws display::ConfigError when points are empty or decrease.
    explicit TransferFunction(std::vector<display::TfPoint> points);

    Rgba sample(double value) const;
    const std::vector<display::TfPoint>& points() const { return points_; }
    /// Smallest and largest value where alpha > 0 (empty-space culling uses it); lo > hi when
    /// the function is transparent everywhere.
    void opaqueRange(double& lo, double& hi) const;

private:
    std::vector<display::TfPoint> points_;
};

/// Reads config/presets/<name>.json.
TransferFunction loadPreset(const std::filesystem::path& presetDir, const std::string& name);
/// Inline points if given, else the named preset from presetDir.
TransferFunction resolveTransferFunction(const display::TransferFunctionSpec& spec,
                                         const std::filesystem::path& presetDir);

}  // namespace lightbox::raycast
