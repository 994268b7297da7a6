/// @brief Maps a SpaceMouse 6-DoF state to incremental model-transform changes (dead zone,
/// per-axis sensitivity and signs from config/input/spacemouse.json) and buttons to actions.
#pragma once

#include "lightbox/input/SpaceMouseReport.h"

#include <array>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace lightbox::input {

/// A bad config or recording file: one line, `<file>: <field or line> <reason>`.
class ConfigError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// What a button does on the page's model.
enum class ButtonAction {
    None,
    ResetView,
    NextPreset,
    PreviousPreset,
    SnapAnterior,   ///< AP view
    SnapLateral,
    SnapAxial,
    ToggleRotation, ///< rotation on/off (translate-only mode)
};
std::string_view toString(ButtonAction action);
std::optional<ButtonAction> buttonActionFromString(std::string_view name);

/// One output axis: which device axis (0..2 of the same group) drives it, sign and gain.
struct AxisMapping {
    int source = 0;
    double sign = 1.0;
    double sensitivity = 1.0;
};

struct MotionConfig {
    double fullScale = 350.0;          ///< device counts at full deflection
    double deadZone = 0.05;            ///< fraction of full scale, [0, 1)
    double translateMmPerSecond = 150.0;
    double rotateDegPerSecond = 90.0;
    double maxStepSeconds = 0.1;       ///< longer gaps integrate as this (no jump after a stall)
    std::array<AxisMapping, 3> translation{{{0, 1, 1}, {1, 1, 1}, {2, 1, 1}}};
    std::array<AxisMapping, 3> rotation{{{0, 1, 1}, {1, 1, 1}, {2, 1, 1}}};
    std::map<int, ButtonAction> buttons;  ///< button index -> action
};

/// Parses config text (see README.md for the keys); unknown keys are refused.
MotionConfig parseMotionConfig(std::string_view text, const std::string& sourceName);
MotionConfig loadMotionConfig(const std::filesystem::path& path);

/// An increment of the model transform, in world axes: translate mm, rotate degrees about the
/// world x, y, z axes through a pivot (rotation applied x, then y, then z).
struct MotionDelta {
    std::array<double, 3> translateMm{};
    std::array<double, 3> rotateDeg{};
    bool isZero() const;
};

/// Row-major 4x4 of `delta` about `pivot` (world mm): T(translate) * T(pivot) * R * T(-pivot).
std::array<double, 16> deltaMatrix(const MotionDelta& delta, const std::array<double, 3>& pivot);
/// The new model matrix (row-major, as Scene JSON `model.matrix`): deltaMatrix * model.
std::array<double, 16> applyDelta(const std::array<double, 16>& model, const MotionDelta& delta,
                                  const std::array<double, 3>& pivot);

class MotionMapper {
public:
    explicit MotionMapper(MotionConfig config);

    /// Deflection after the dead zone, in [-1, 1]: 0 inside it, then rescaled linearly so that
    /// the edge of the dead zone is 0 and full scale is 1.
    double shape(int counts) const;
    /// Rate (mm/s, deg/s) the state asks for.
    MotionDelta rate(const MotionState& state) const;
    /// The change over `seconds` (clamped to [0, maxStepSeconds]) held at `state`.
    MotionDelta step(const MotionState& state, double seconds) const;
    /// Integrates by elapsed time between calls: the first call only starts the clock.
    MotionDelta advance(const MotionState& state, std::chrono::steady_clock::time_point now);
    /// Actions of the buttons pressed between two bitmasks (presses only, in button order).
    std::vector<ButtonAction> pressedActions(std::uint64_t before, std::uint64_t after) const;

    void setRotationEnabled(bool enabled) { rotationEnabled_ = enabled; }
    bool rotationEnabled() const { return rotationEnabled_; }
    const MotionConfig& config() const { return config_; }

private:
    MotionConfig config_;
    bool rotationEnabled_ = true;
    std::optional<std::chrono::steady_clock::time_point> last_;
};

}  // namespace lightbox::input
